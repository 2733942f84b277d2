//! The audit of an author's build order: an imported model's bricks
//! replayed in the author's order under a mask, every step that fails
//! with its constraint, and, where some step fails, the proposal: the same
//! bricks in an order that passes, as close to the author's as the search
//! keeps it ([`crate::plan::reorder`]), with the bricks it moved.
//!
//! The replay does not stop at the first failure: a brick the mask rejects
//! for O, the path to the plate, S or U is placed anyway (the author's
//! model goes on), so every failing step is found, not just the first.

use std::ops::Range;

use crate::brick::{Inventory, Library};
use crate::env::BuildState;
use crate::format::export::ldraw_in_frame;
use crate::format::ldraw::{runs, Model};
use crate::format::plan::Plan;
use crate::mask::{check_cheap, check_costly, check_plan, Mask, Rejection};
use crate::plan::reorder::{reorder, ReorderError};
use crate::plan::Budget;
use crate::stability::Analyzer;

/// A step of the author's order that the mask rejects.
#[derive(Debug, Clone, PartialEq)]
pub struct StepFault {
    /// The brick's place in the author's order (from 0).
    pub brick: usize,
    /// The author's step it belongs to (from 0).
    pub step: usize,
    /// What rejects it.
    pub rejection: Rejection,
    /// S: the weakest brick failed at an earlier step already (as the brick
    /// placed, or as the weakest one of an S failure; its index in the
    /// author's order): the step may add no failure of its own, the earlier
    /// one persists.
    pub follows: Option<usize>,
}

/// A brick the proposal places elsewhere than the author did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Moved {
    /// Its place in the author's order (from 0).
    pub brick: usize,
    /// Its place in the proposal (from 0).
    pub to: usize,
}

/// An order of the model's bricks that passes the mask.
#[derive(Debug, Clone, PartialEq)]
pub struct Proposal {
    /// The author's brick indices in the proposed order.
    pub order: Vec<usize>,
    /// The bricks in that order, with their colours.
    pub plan: Plan,
    /// Its steps: the author's, split where a moved brick comes in (a
    /// step is a run of bricks of one author step).
    pub steps: Vec<Range<usize>>,
    /// The fewest bricks that, taken out and put back elsewhere, turn the
    /// author's order into the proposal (those off a longest common
    /// subsequence of the two), by author index.
    pub moved: Vec<Moved>,
    /// The author's steps (from 0) that lose a moved brick.
    pub changed_steps: Vec<usize>,
    /// The weakest brick's score after each step (masks with S).
    pub max_scores: Vec<Option<f64>>,
}

/// The audit of a model under a mask.
#[derive(Debug, Clone, PartialEq)]
pub struct Audit {
    /// The mask it was replayed with.
    pub mask: Mask,
    /// Every step of the author's order the mask rejects, in order.
    pub faults: Vec<StepFault>,
    /// The model's bricks.
    pub bricks: usize,
    /// Bricks the replay checked before the budget ran out (all of them
    /// unless it did).
    pub replayed: usize,
    /// Where some step fails: the proposal, or why none was found (none
    /// when the replay did not finish).
    pub proposal: Option<Result<Proposal, ReorderError>>,
}

impl Audit {
    /// Whether the author's order passes the mask (every brick replayed,
    /// none failing).
    pub fn valid(&self) -> bool {
        self.faults.is_empty() && self.replayed == self.bricks
    }
}

/// The build state an audit starts from: nothing built, the model's shape
/// as the target, its bricks as the inventory, one step per brick.
pub fn start_state(model: &Model, library: &Library) -> BuildState {
    BuildState::new(
        library.clone(),
        model.shape.clone(),
        Inventory::counting(library, model.plan.steps.iter().map(|p| p.kind)),
        model.plan.steps.len(),
    )
}

/// What a replay found: every step that fails, as far as it got.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    /// The failing steps, in order.
    pub faults: Vec<StepFault>,
    /// Bricks replayed: all of them, unless the budget ran out first.
    pub replayed: usize,
}

/// Replays the author's order under `mask`: every step that fails, as long
/// as `budget` lasts (asked before each brick: the robot's U can take a
/// second a step on a structure that has failed already).
pub fn replay(
    model: &Model,
    library: &Library,
    mask: Mask,
    analyzer: &Analyzer,
    budget: &mut dyn Budget,
) -> Replay {
    let analyzer = &analyzer.interrupted_by(budget.interrupt());
    let mut state = start_state(model, library);
    let mut faults: Vec<StepFault> = Vec::new();
    let mut failed = vec![false; model.plan.steps.len()];
    for (i, p) in model.plan.steps.iter().enumerate() {
        if budget.exhausted() {
            return Replay {
                faults,
                replayed: i,
            };
        }
        // As the planners check: the cheap stage (with the path to the
        // plate, so a floating brick is named as such), then S and U.
        let verdict = check_cheap(&state, p, mask.cheap_stage())
            .and_then(|()| check_costly(&mut state, p, mask, analyzer, None));
        if verdict.as_ref().is_err_and(Rejection::cut_short) {
            // No verdict for this brick: the replay got this far.
            return Replay {
                faults,
                replayed: i,
            };
        }
        match verdict {
            Ok(_) => {
                state.apply(*p);
            }
            Err(rejection) => {
                // The author's model goes on past a brick that would fall or
                // cannot be pressed; one that collides or is out of stock
                // cannot be placed at all (an import never has one).
                let placeable = !matches!(
                    rejection,
                    Rejection::Collision { .. }
                        | Rejection::OutsideWorkspace
                        | Rejection::Inventory { .. }
                );
                let follows = match rejection {
                    Rejection::Stability { brick, .. } if brick != i && failed[brick] => {
                        Some(brick)
                    }
                    _ => None,
                };
                // A brick fails from here on: the one placed, and the
                // weakest one of an S failure.
                failed[i] = true;
                if let Rejection::Stability { brick, .. } = rejection {
                    failed[brick] = true;
                }
                faults.push(StepFault {
                    brick: i,
                    step: model.step_of(i),
                    rejection,
                    follows,
                });
                if placeable {
                    state.apply(*p);
                }
            }
        }
    }
    Replay {
        faults,
        replayed: model.plan.steps.len(),
    }
}

/// A fault in words, numbered as people count (bricks and steps from 1):
/// "brick 5 (line 12, 1x8) in step 3: S, brick 1 (line 6) scores 1.0000
/// (…)".
pub fn describe(model: &Model, library: &Library, f: &StepFault) -> String {
    let name = |b: usize| {
        let line = model.lines.get(b).copied().unwrap_or(0);
        let kind = &library.kind(model.plan.steps[b].kind).name;
        format!("brick {} (line {line}, {kind})", b + 1)
    };
    let why = match &f.rejection {
        Rejection::Stability {
            brick,
            score,
            failure,
        } => {
            let mut s = format!("stability: {} scores {score:.4}", name(*brick));
            if let Some(why) = failure {
                s.push_str(&format!(" ({why})"));
            }
            s
        }
        Rejection::Collision { brick, .. } => format!("collision: it overlaps {}", name(*brick)),
        r => r.to_string(),
    };
    let persists = if f.follows.is_some() {
        " (a brick that failed before)"
    } else {
        ""
    };
    format!("{} in step {}: {why}{persists}", name(f.brick), f.step + 1)
}

/// Audits `model` under `mask`: the replay, and where it fails the proposal,
/// both within `budget`.
pub fn audit(
    model: &Model,
    library: &Library,
    mask: Mask,
    analyzer: &Analyzer,
    budget: &mut dyn Budget,
) -> Audit {
    let Replay { faults, replayed } = replay(model, library, mask, analyzer, budget);
    let bricks = model.plan.steps.len();
    // A replay the budget cut short leaves no budget for a search.
    let proposal = (replayed == bricks && !faults.is_empty())
        .then(|| propose(model, library, mask, analyzer, budget));
    Audit {
        mask,
        faults,
        bricks,
        replayed,
        proposal,
    }
}

/// The proposal: the reordering, re-checked with the mask as the final
/// arbiter, and what it moved.
pub fn propose(
    model: &Model,
    library: &Library,
    mask: Mask,
    analyzer: &Analyzer,
    budget: &mut dyn Budget,
) -> Result<Proposal, ReorderError> {
    let start = start_state(model, library);
    finished_model(&start, &model.plan.steps, mask, analyzer, budget)?;
    let order = reorder(&start, &model.plan.steps, mask, analyzer, budget)?;
    let steps: Vec<_> = order.iter().map(|&i| model.plan.steps[i]).collect();
    let check = check_plan(start, &steps, mask, analyzer);
    debug_assert!(check.fault.is_none(), "the reordering passes the mask");
    let colours = if model.plan.colours.is_empty() {
        Vec::new()
    } else {
        order.iter().map(|&i| model.plan.colour(i)).collect()
    };
    let author_steps: Vec<usize> = order.iter().map(|&i| model.step_of(i)).collect();
    let groups = runs(&author_steps);
    let kept = longest_increasing(&order);
    let mut moved: Vec<Moved> = order
        .iter()
        .enumerate()
        .filter(|&(at, _)| !kept[at])
        .map(|(to, &brick)| Moved { brick, to })
        .collect();
    moved.sort_by_key(|m| m.brick);
    let mut changed_steps: Vec<usize> = moved.iter().map(|m| model.step_of(m.brick)).collect();
    changed_steps.dedup();
    Ok(Proposal {
        plan: Plan {
            shape: model.plan.shape.clone(),
            steps,
            colours,
        },
        steps: groups,
        moved,
        changed_steps,
        max_scores: check.steps.iter().map(|s| s.max_score).collect(),
        order,
    })
}

/// The proposal as an LDraw model: flattened, in the author's coordinates,
/// under the author's header, a `0 STEP` per proposal step.
pub fn proposal_ldraw(model: &Model, library: &Library, p: &Proposal) -> String {
    ldraw_in_frame(
        &p.plan,
        library,
        Some(&p.steps),
        &model.frame,
        Some(&model.header),
    )
}

/// What no order can mend: a brick of the finished model not linked to
/// the plate (where the mask wants every brick linked), or a finished
/// model that fails S (the step that completes its failing part fails in
/// any order). Spares the search a hopeless walk through every order.
fn finished_model(
    start: &BuildState,
    bricks: &[crate::placement::Placement],
    mask: Mask,
    analyzer: &Analyzer,
    budget: &mut dyn Budget,
) -> Result<(), ReorderError> {
    if !mask.needs_path_to_plate() {
        return Ok(());
    }
    let mut state = start.clone();
    for p in bricks {
        state.apply(*p);
    }
    if let Some(brick) = (0..bricks.len()).find(|&b| !state.is_grounded(b)) {
        return Err(ReorderError::Floating { brick });
    }
    if mask.runs_stability() {
        // One cold analysis of the whole model, under the budget.
        let a = analyzer
            .interrupted_by(budget.interrupt())
            .analyse(&state.assembly);
        if a.interrupted() {
            return Err(ReorderError::TimeLimit { best: 0, nodes: 0 });
        }
        if !a.passes() {
            let (brick, score) = a.weakest().unwrap_or((0, 1.0));
            return Err(ReorderError::Unstable { brick, score });
        }
    }
    Ok(())
}

/// Marks the positions of one longest increasing subsequence of `seq`
/// (patience sorting, O(n log n)).
fn longest_increasing(seq: &[usize]) -> Vec<bool> {
    // tails[l]: position of the smallest tail of an increasing run of
    // length l + 1; back[i]: the position before i on its run.
    let mut tails: Vec<usize> = Vec::new();
    let mut back: Vec<Option<usize>> = vec![None; seq.len()];
    for (i, &v) in seq.iter().enumerate() {
        let l = tails.partition_point(|&t| seq[t] < v);
        back[i] = l.checked_sub(1).map(|p| tails[p]);
        if l == tails.len() {
            tails.push(i);
        } else {
            tails[l] = i;
        }
    }
    let mut keep = vec![false; seq.len()];
    let mut at = tails.last().copied();
    while let Some(i) = at {
        keep[i] = true;
        at = back[i];
    }
    keep
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fewest_moves_turn_one_order_into_the_other() {
        let kept = |s: &[usize]| -> Vec<usize> {
            let k = longest_increasing(s);
            s.iter().zip(&k).filter(|x| *x.1).map(|x| *x.0).collect()
        };
        assert_eq!(kept(&[0, 1, 2, 3]), vec![0, 1, 2, 3]);
        // One brick delayed: only it moves.
        assert_eq!(kept(&[0, 2, 3, 1, 4]), vec![0, 2, 3, 4]);
        assert_eq!(kept(&[3, 2, 1, 0]).len(), 1);
        assert!(kept(&[]).is_empty());
    }
}
