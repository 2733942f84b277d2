//! A given set of bricks in an order that passes the mask, as close to a
//! given order as the search can keep it: the audit's proposal for an
//! author's model ([`crate::audit`]).
//!
//! The search is a depth-first search whose every node tries the bricks
//! left in the author's order, so the first complete order it finds is the
//! valid order that comes first when orders are compared brick by brick in
//! the author's ranking (the lexicographically least): a brick that fails
//! is passed by and comes back as soon as it passes, right after the step
//! that made it possible. A placement that shuts a brick still to come in
//! for good (O: both layers around it blocked) is passed by at once.

use std::collections::BTreeSet;

use crate::env::BuildState;
use crate::mask::stability::StabilityCache;
use crate::mask::{check_cheap, check_costly, Mask};
use crate::placement::Placement;
use crate::stability::Analyzer;

use super::Budget;

/// Why no order was found.
#[derive(Debug, Clone, PartialEq)]
pub enum ReorderError {
    /// The budget ran out; the longest valid prefix placed this many bricks.
    TimeLimit {
        /// Bricks of the longest valid prefix.
        best: usize,
        /// Search nodes.
        nodes: u64,
    },
    /// The finished model has a brick not linked to the plate: no order
    /// can pass a mask that wants every brick linked.
    Floating {
        /// The brick (its index in the given order).
        brick: usize,
    },
    /// The finished model itself fails S: whatever the order, the step
    /// that completes the failing part fails.
    Unstable {
        /// The weakest brick (its index in the given order).
        brick: usize,
        /// Its score.
        score: f64,
    },
    /// No order of these bricks passes the mask.
    Exhausted {
        /// Bricks of the longest valid prefix.
        best: usize,
        /// Search nodes.
        nodes: u64,
    },
}

impl std::fmt::Display for ReorderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReorderError::TimeLimit { best, nodes } => write!(
                f,
                "the time limit ran out after {nodes} search nodes (the longest valid start placed {best} bricks)"
            ),
            ReorderError::Floating { brick } => write!(
                f,
                "brick {} is not linked to the plate in the finished model, so no order can pass",
                brick + 1
            ),
            ReorderError::Unstable { brick, score } => write!(
                f,
                "the finished model itself does not stand (brick {} scores {score:.4}), so no order can pass",
                brick + 1
            ),
            ReorderError::Exhausted { best, nodes } => write!(
                f,
                "no order of the model's bricks passes the mask ({nodes} search nodes; the longest valid start placed {best} bricks)"
            ),
        }
    }
}

/// The indices of `bricks` in the valid order that comes first in their
/// own ranking, built from `start` (nothing built; its target the bricks'
/// voxels, its inventory holding them).
pub fn reorder(
    start: &BuildState,
    bricks: &[Placement],
    mask: Mask,
    analyzer: &Analyzer,
    budget: &mut dyn Budget,
) -> Result<Vec<usize>, ReorderError> {
    let n = bricks.len();
    // Each node tries every brick left: the analyses stop with the budget.
    let analyzer = &analyzer.interrupted_by(budget.interrupt());
    let mut state = start.clone();
    let mut left: BTreeSet<usize> = (0..n).collect();
    let mut order: Vec<usize> = Vec::with_capacity(n);
    let mut cache = StabilityCache::new();
    // The bricks of each layer, for the re-check after a placement.
    let layers = state.target.dims().z as usize;
    let mut by_layer: Vec<Vec<usize>> = vec![Vec::new(); layers];
    for (i, b) in bricks.iter().enumerate() {
        if let Some(l) = by_layer.get_mut(b.z as usize) {
            l.push(i);
        }
    }
    let stage = mask.cheap_stage();
    let permanent = mask.permanent_stage();
    let (mut nodes, mut best) = (0u64, 0usize);
    let mut cursor = 0usize;
    while order.len() < n {
        nodes += 1;
        if budget.exhausted() {
            return Err(ReorderError::TimeLimit { best, nodes });
        }
        let mut chosen = None;
        // The bricks left from `cursor` on, in order; `left` changes only
        // at the brick tried, so each step asks for the next one after it.
        let mut from = cursor;
        while let Some(&i) = left.range(from..).next() {
            from = i + 1;
            let p = &bricks[i];
            if check_cheap(&state, p, stage).is_err()
                || check_costly(&mut state, p, mask, analyzer, Some(&mut cache)).is_err()
            {
                continue;
            }
            state.apply(*p);
            left.remove(&i);
            if shuts_in(&state, p, bricks, &left, &by_layer, permanent) {
                state.undo();
                left.insert(i);
                continue;
            }
            chosen = Some(i);
            break;
        }
        match chosen {
            Some(i) => {
                order.push(i);
                best = best.max(order.len());
                budget.progress(state.built.len(), state.target.voxels.len(), order.len());
                cursor = 0;
            }
            None => {
                let Some(last) = order.pop() else {
                    return Err(ReorderError::Exhausted { best, nodes });
                };
                state.undo();
                left.insert(last);
                cursor = last + 1;
            }
        }
    }
    Ok(order)
}

/// Whether placing `p` (the last brick of `state`) left a brick still to
/// come that the mask's permanent constraints now reject: only the bricks
/// right above and below it can have changed.
fn shuts_in(
    state: &BuildState,
    p: &Placement,
    bricks: &[Placement],
    left: &BTreeSet<usize>,
    by_layer: &[Vec<usize>],
    permanent: Mask,
) -> bool {
    let f = p.footprint(&state.library);
    let near = [p.z.checked_sub(1), Some(p.z + 1)];
    near.into_iter().flatten().any(|z| {
        by_layer.get(z as usize).is_some_and(|layer| {
            layer.iter().any(|&q| {
                if !left.contains(&q) {
                    return false;
                }
                f.overlaps_in_plan(&bricks[q].footprint(&state.library))
                    && check_cheap(state, &bricks[q], permanent).is_err()
            })
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::{Inventory, Library};
    use crate::grid::{Dims, Shape};
    use crate::mask::check_plan;
    use crate::plan::NodeBudget;

    fn state_of(lib: &Library, bricks: &[Placement]) -> BuildState {
        let cells: Vec<_> = bricks
            .iter()
            .flat_map(|p| p.footprint(lib).cells())
            .collect();
        let hi = |a: usize| cells.iter().map(|c| c[a] + 1).max().unwrap_or(1);
        let dims = Dims::new(hi(0), hi(1), hi(2)).unwrap();
        BuildState::new(
            lib.clone(),
            Shape::new("t", dims, &cells).unwrap(),
            Inventory::counting(lib, bricks.iter().map(|p| p.kind)),
            bricks.len(),
        )
    }

    #[test]
    fn a_valid_order_is_kept_and_a_shut_in_brick_goes_first() {
        let lib = Library::standard();
        let k = |id| lib.index_of(id).unwrap();
        // A 1x1 column of three: bottom, top, then middle (shut in between
        // two built layers: O rejects it).
        let col = [
            Placement::new(&lib, k(10), 0, 0, 0, 0),
            Placement::new(&lib, k(10), 0, 0, 2, 0),
            Placement::new(&lib, k(10), 0, 0, 1, 0),
        ];
        let start = state_of(&lib, &col);
        let analyzer = Analyzer::new();
        let order = reorder(
            &start,
            &col,
            Mask::Operable,
            &analyzer,
            &mut NodeBudget(1000),
        )
        .unwrap();
        // The top comes after the middle, which is passed by until the
        // bottom stands: bottom, middle, top.
        assert_eq!(order, vec![0, 2, 1]);
        let steps: Vec<_> = order.iter().map(|&i| col[i]).collect();
        assert!(check_plan(start.clone(), &steps, Mask::Operable, &analyzer)
            .fault
            .is_none());
        // An order that already passes is returned as it is.
        let good = [col[0], col[2], col[1]];
        let order = reorder(&start, &good, Mask::Full, &analyzer, &mut NodeBudget(1000)).unwrap();
        assert_eq!(order, vec![0, 1, 2]);
    }

    #[test]
    fn bricks_no_order_can_place_are_reported() {
        let lib = Library::standard();
        let k = |id| lib.index_of(id).unwrap();
        // A 1x1 floating over the plate: S (and its path to the plate)
        // rejects it in every order.
        let bricks = [
            Placement::new(&lib, k(10), 0, 0, 0, 0),
            Placement::new(&lib, k(10), 2, 0, 1, 0),
        ];
        let start = state_of(&lib, &bricks);
        let analyzer = Analyzer::new();
        let err = reorder(
            &start,
            &bricks,
            Mask::Full,
            &analyzer,
            &mut NodeBudget(1000),
        )
        .unwrap_err();
        assert_eq!(err, ReorderError::Exhausted { best: 1, nodes: 3 });
        assert!(matches!(
            reorder(&start, &bricks, Mask::Full, &analyzer, &mut NodeBudget(1)),
            Err(ReorderError::TimeLimit { .. })
        ));
    }
}
