//! Why a build cannot go on: the voxel a partial build is stuck at, and what
//! rejects every brick that could cover it.
//!
//! Planners that give up return their deepest partial build; [`blocker`]
//! replays the mask around its uncovered voxels so the user hears which
//! voxel is stuck and which constraint blocks it (`robot: no grasp side has
//! room for the gripper` ×3, `stability: the brick of step 9 scores 1.02` ×2,
//! …), not only that the time ran out.

use std::fmt;

use super::{Impossibility, PlanError};
use crate::env::BuildState;
use crate::grid::Cell;
use crate::mask::{self, Constraint, Mask, Rejection};
use crate::placement::Placement;
use crate::stability::Analyzer;

/// An uncovered voxel that no placement can cover now, with every rejection.
#[derive(Debug, Clone, PartialEq)]
pub struct Blocker {
    /// The stuck voxel.
    pub cell: Cell,
    /// Each placement covering it (inside the target) and why it fails.
    pub rejections: Vec<(Placement, Rejection)>,
    /// Whether some placement only lacks a link to the plate, so a later
    /// brick above or below could still free the voxel.
    pub may_free_later: bool,
}

impl Blocker {
    /// The rejections grouped by constraint, most frequent first but
    /// collisions (the plan's own bricks in the way) last, each with its count
    /// and first reason.
    pub fn by_constraint(&self) -> Vec<(Constraint, usize, &Rejection)> {
        let mut groups: Vec<(Constraint, usize, &Rejection)> = Vec::new();
        for (_, r) in &self.rejections {
            match groups.iter_mut().find(|g| g.0 == r.constraint()) {
                Some(g) => g.1 += 1,
                None => groups.push((r.constraint(), 1, r)),
            }
        }
        groups.sort_by_key(|g| (g.0 == Constraint::Collision, std::cmp::Reverse(g.1)));
        groups
    }
}

impl fmt::Display for Blocker {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "voxel {:?} has no valid brick", self.cell)?;
        if self.rejections.is_empty() {
            return write!(f, " (no brick left fits it)");
        }
        f.write_str(": ")?;
        for (i, (_, n, r)) in self.by_constraint().into_iter().enumerate() {
            if i > 0 {
                f.write_str("; ")?;
            }
            write!(f, "{n}× {r}")?;
        }
        Ok(())
    }
}

/// The first uncovered voxel of `state` (lowest layer first) that no
/// placement can cover now under `mask`, preferring one that no later brick
/// can free (none of its placements only lacks a link to the plate).
/// `max_checks` bounds the stability and robot checks run (each may solve
/// LPs); `None` when every voxel looked at has a valid brick or the bound is
/// reached before a stuck voxel is found.
pub fn blocker(
    state: &mut BuildState,
    mask: Mask,
    analyzer: &Analyzer,
    max_checks: usize,
) -> Option<Blocker> {
    let uncovered: Vec<Cell> = state
        .target
        .voxels
        .iter()
        .filter(|&c| !state.built.contains(c))
        .collect();
    // With S, floating bricks are reported as such, not as an unbalanced LP.
    let cheap = mask.cheap_stage();
    let mut checks = 0usize;
    let mut fallback = None;
    'voxels: for c in uncovered {
        let mut rejections = Vec::new();
        for p in mask::placements_covering(state, c) {
            let r = match mask::check_cheap(state, &p, cheap) {
                Err(Rejection::Task { .. }) => continue,
                Err(r) => Err(r),
                Ok(()) if mask.runs_stability() => {
                    if checks >= max_checks {
                        break 'voxels;
                    }
                    checks += 1;
                    mask::check_costly(state, &p, mask, analyzer, None).map(|_| ())
                }
                Ok(()) => Ok(()),
            };
            match r {
                Ok(()) => continue 'voxels,
                // The analyzer's time ran out: nothing more is known.
                Err(r) if r.cut_short() => break 'voxels,
                Err(r) => rejections.push((p, r)),
            }
        }
        let may_free_later = rejections
            .iter()
            .any(|(_, r)| matches!(r, Rejection::Floating));
        let b = Blocker {
            cell: c,
            rejections,
            may_free_later,
        };
        if !may_free_later {
            return Some(b);
        }
        fallback.get_or_insert(b);
    }
    fallback
}

/// Stability and robot checks [`why_no_plan`] may spend.
pub const EXPLAIN_CHECKS: usize = 200;

/// The planner's error in words, followed for a time limit (or a stuck
/// policy) by the voxel its deepest partial build is stuck at for good, when
/// there is one (`start` is the state the planner began from; the partial
/// build is replayed on a copy). The edge gives `analyzer` an interrupt
/// [`crate::limits::EXPLAIN_SECONDS`] away, so the explanation cannot
/// outlast the planner by more.
pub fn why_no_plan(start: &BuildState, err: &PlanError, mask: Mask, analyzer: &Analyzer) -> String {
    let best_partial = match err {
        PlanError::TimeLimit { best_partial, .. } => best_partial,
        PlanError::PolicyStuck { partial, .. } => partial,
        _ => return err.to_string(),
    };
    let mut s = start.clone();
    for p in best_partial {
        s.apply(*p);
    }
    // Only a voxel that no later brick can free explains the failure; one
    // that merely waits for a brick to hang from says nothing.
    match blocker(&mut s, mask, analyzer, EXPLAIN_CHECKS) {
        Some(b) if !b.may_free_later => format!("{err}; there, {b}"),
        _ => err.to_string(),
    }
}

/// A limit a failed plan ran into (an edge says how to raise it: a flag,
/// a request field, a field of the page).
#[derive(Debug, Clone, PartialEq)]
pub enum LimitHit {
    /// The step limit; `needed`: a lower bound on the steps the target needs,
    /// when it is known to exceed the limit.
    Steps {
        /// The limit.
        limit: usize,
        /// At least this many steps are needed.
        needed: Option<usize>,
    },
    /// The inventory: the kinds (brick ids) its best partial build used up,
    /// or, empty, too few studs in all.
    Inventory {
        /// Kinds that ran out (brick ids).
        ran_out: Vec<u32>,
        /// Their names, aligned.
        names: Vec<String>,
    },
}

impl fmt::Display for LimitHit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LimitHit::Steps {
                limit,
                needed: Some(n),
            } => write!(
                f,
                "the step limit of {limit} is too low (at least {n} steps are needed)"
            ),
            LimitHit::Steps {
                limit,
                needed: None,
            } => {
                write!(f, "the step limit of {limit} cut the search short")
            }
            LimitHit::Inventory { ran_out, .. } if ran_out.is_empty() => {
                write!(f, "the inventory holds too few bricks")
            }
            LimitHit::Inventory { ran_out, names } => {
                let kinds: Vec<String> = ran_out
                    .iter()
                    .zip(names)
                    .map(|(id, n)| format!("{n} (id {id})"))
                    .collect();
                write!(f, "the inventory ran out of {}", kinds.join(", "))
            }
        }
    }
}

/// The limits (step limit, inventory) that `err` shows `start` ran into:
/// an impossibility names one, and a search that ran out of time did when
/// its best partial build used every step allowed or every brick of kinds
/// the rest of the target could have used.
pub fn limits_hit(start: &BuildState, err: &PlanError) -> Vec<LimitHit> {
    let partial = match err {
        PlanError::Impossible(Impossibility::TooFewSteps { needed, max_steps }) => {
            return vec![LimitHit::Steps {
                limit: *max_steps,
                needed: Some(*needed),
            }]
        }
        PlanError::Impossible(Impossibility::NotEnoughBricks { .. }) => {
            return vec![LimitHit::Inventory {
                ran_out: Vec::new(),
                names: Vec::new(),
            }]
        }
        PlanError::TimeLimit { best_partial, .. } => best_partial,
        PlanError::PolicyStuck { partial, .. } => partial,
        PlanError::Exhausted { rejected, .. } if rejected.step_limit > 0 => {
            return vec![LimitHit::Steps {
                limit: start.max_steps,
                needed: None,
            }]
        }
        _ => return Vec::new(),
    };
    let mut out = Vec::new();
    let cut = matches!(err, PlanError::TimeLimit { rejected, .. } if rejected.step_limit > 0);
    if cut || partial.len() >= start.max_steps {
        out.push(LimitHit::Steps {
            limit: start.max_steps,
            needed: None,
        });
    }
    let mut s = start.clone();
    for p in partial {
        s.apply(*p);
    }
    // Kinds used up that could still cover some uncovered voxel.
    let ran_out: Vec<usize> = (0..s.library.len())
        .filter(|&k| start.inventory.count(k) > 0 && s.inventory.count(k) == 0)
        .filter(|&k| {
            let mut fresh = s.clone();
            fresh.inventory.counts[k] = 1;
            s.target.voxels.iter().any(|c| {
                !s.built.contains(c)
                    && mask::placements_covering(&fresh, c)
                        .iter()
                        .any(|p| p.kind == k && mask::task::check(&fresh, p).is_ok())
            })
        })
        .collect();
    if !ran_out.is_empty() {
        out.push(LimitHit::Inventory {
            ran_out: ran_out.iter().map(|&k| s.library.kind(k).id).collect(),
            names: ran_out
                .iter()
                .map(|&k| s.library.kind(k).name.clone())
                .collect(),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::{Inventory, Library};
    use crate::grid::{Dims, Shape};

    #[test]
    fn a_voxel_walled_in_above_and_below_is_blocked_by_operability() {
        // A 1x1 column of three voxels with the bottom and top built: the
        // middle one can only take a 1x1, pressed on from neither side.
        let lib = Library::standard();
        let d = Dims::new(1, 1, 3).unwrap();
        let shape = Shape::new("c", d, &[[0, 0, 0], [0, 0, 1], [0, 0, 2]]).unwrap();
        let mut s = BuildState::new(lib.clone(), shape, Inventory::unlimited(&lib), 10);
        let one = lib.index_of(10).unwrap();
        s.apply(Placement::new(&lib, one, 0, 0, 0, 0));
        // The top brick hangs from nothing in reality, but the state accepts
        // it: enough to wall the middle voxel in.
        s.apply(Placement::new(&lib, one, 0, 0, 2, 0));
        let b = blocker(&mut s, Mask::Operable, &Analyzer::new(), 10).expect("stuck");
        assert_eq!(b.cell, [0, 0, 1]);
        assert_eq!(b.by_constraint()[0].0, Constraint::Operability);
        assert!(!b.may_free_later);
        assert!(b.to_string().contains("operability"), "{b}");
    }

    #[test]
    fn a_time_limit_is_explained_from_its_partial_build() {
        let lib = Library::standard();
        let d = Dims::new(1, 1, 3).unwrap();
        let shape = Shape::new("c", d, &[[0, 0, 0], [0, 0, 1], [0, 0, 2]]).unwrap();
        let start = BuildState::new(lib.clone(), shape, Inventory::unlimited(&lib), 10);
        let one = lib.index_of(10).unwrap();
        let err = PlanError::TimeLimit {
            best_covered: 2,
            target: 3,
            nodes: 7,
            best_partial: vec![
                Placement::new(&lib, one, 0, 0, 0, 0),
                Placement::new(&lib, one, 0, 0, 2, 0),
            ],
            rejected: Default::default(),
        };
        let why = why_no_plan(&start, &err, Mask::Operable, &Analyzer::new());
        assert!(why.starts_with("time limit reached after 7"), "{why}");
        assert!(
            why.contains("voxel [0, 0, 1] has no valid brick: 1× operability"),
            "{why}"
        );
        // A stuck policy is explained the same way.
        let stuck = PlanError::PolicyStuck {
            why: "no valid action after 2 steps".into(),
            partial: vec![
                Placement::new(&lib, one, 0, 0, 0, 0),
                Placement::new(&lib, one, 0, 0, 2, 0),
            ],
        };
        let why = why_no_plan(&start, &stuck, Mask::Operable, &Analyzer::new());
        assert!(
            why.starts_with("the policy got stuck: no valid action")
                && why.contains("voxel [0, 0, 1] has no valid brick"),
            "{why}"
        );
        // Errors without a partial build are told as they are.
        let none = PlanError::Exhausted {
            nodes: 3,
            rejected: Default::default(),
        };
        assert_eq!(
            why_no_plan(&start, &none, Mask::Full, &Analyzer::new()),
            none.to_string()
        );
    }

    #[test]
    fn a_free_voxel_is_not_a_blocker() {
        let lib = Library::standard();
        let d = Dims::new(2, 1, 1).unwrap();
        let shape = Shape::new("w", d, &[[0, 0, 0], [1, 0, 0]]).unwrap();
        let mut s = BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 10);
        assert_eq!(blocker(&mut s, Mask::Full, &Analyzer::new(), 10), None);
    }
}
