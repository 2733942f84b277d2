//! Planners: from a start [`BuildState`] to a complete, valid sequence of placements.
//!
//! [`search::SearchPlanner`] is the training-free planner. Time limits enter as
//! a [`Budget`], so the core stays free of clocks (the CLI passes a wall-clock
//! budget, tests and the browser may pass a node budget).

pub mod deploy;
pub mod explain;
pub mod mcts;
pub mod reorder;
pub mod search;

use std::fmt;

use crate::env::BuildState;
use crate::grid::Cell;
use crate::placement::Placement;
use crate::stability::Interrupt;

/// Decides when a search must stop.
pub trait Budget {
    /// Called once per unit of work (a search node, an MCTS placement try);
    /// `true` stops the search.
    fn exhausted(&mut self) -> bool;

    /// The planner's best partial build grew to `covered` of `target`
    /// voxels in `steps` steps (valid under the mask): a partial result to
    /// show while it runs.
    fn progress(&mut self, covered: usize, target: usize, steps: usize) {
        let _ = (covered, target, steps);
    }

    /// A planner that commits to one action at a time (MCTS) begins
    /// deciding its next one.
    fn decision(&mut self) {}

    /// Whether the current decision's share of the budget is spent (take the
    /// best action found so far); never, unless the budget has per-decision
    /// shares.
    fn decision_spent(&mut self) -> bool {
        false
    }

    /// The same limit as a test the stability analysis asks inside its
    /// simplex (every few pivots), so that one long LP cannot overrun it: it
    /// answers true once [`Budget::exhausted`] would. None by default (a
    /// budget of nodes counts no pivots).
    fn interrupt(&self) -> Interrupt {
        Interrupt::never()
    }
}

/// A budget of search nodes.
#[derive(Debug, Clone, Copy)]
pub struct NodeBudget(pub u64);

impl Budget for NodeBudget {
    fn exhausted(&mut self) -> bool {
        if self.0 == 0 {
            return true;
        }
        self.0 -= 1;
        false
    }
}

/// A complete plan and what it cost to find.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOutcome {
    /// The placements in build order.
    pub steps: Vec<Placement>,
    /// The weakest brick's score after each step (when the mask ran S).
    pub step_scores: Vec<Option<f64>>,
    /// How the robot performs each step (mask `robot`), else empty or `None`s.
    pub manipulations: Vec<Option<crate::mask::robot::Manipulation>>,
    /// Search nodes expanded.
    pub nodes: u64,
    /// Stability LPs solved.
    pub lp_solves: u64,
}

/// Why no plan was returned.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanError {
    /// The budget ran out; the deepest partial build covered this many voxels.
    TimeLimit {
        /// Best coverage reached, voxels.
        best_covered: usize,
        /// Target voxels.
        target: usize,
        /// Nodes expanded.
        nodes: u64,
        /// The steps of that deepest partial build (valid under the mask).
        best_partial: Vec<Placement>,
        /// Steps the mask's expensive checks (S, U) turned down on the way.
        rejected: Rejected,
    },
    /// No plan exists, for the reason given.
    Impossible(Impossibility),
    /// A trained policy reached a state where the mask allows nothing, or
    /// ran out of steps.
    PolicyStuck {
        /// The reason, with how much it built.
        why: String,
        /// The steps it took up to there.
        partial: Vec<Placement>,
    },
    /// The search tried every branch its rules allow without success.
    Exhausted {
        /// Nodes expanded.
        nodes: u64,
        /// Steps the mask's expensive checks (S, U) turned down on the way.
        rejected: Rejected,
    },
}

/// How often the expensive checks turned a step down during a search: the
/// reason a search that runs out of time kept backing up.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rejected {
    /// S: some brick scored 1 or more.
    pub stability: u64,
    /// U: no grasp side had room for the gripper.
    pub robot_no_room: u64,
    /// U: the press broke the structure and no support held it.
    pub robot_breaks: u64,
    /// Partial builds abandoned because the steps left could not finish them.
    pub step_limit: u64,
}

impl Rejected {
    /// Counts `r` if it is an S or U rejection.
    pub fn count(&mut self, r: &crate::mask::Rejection) {
        use crate::mask::robot::RobotFault;
        use crate::mask::Rejection;
        match r {
            Rejection::Stability { .. } => self.stability += 1,
            Rejection::Robot {
                fault: RobotFault::NoRoom,
            } => self.robot_no_room += 1,
            Rejection::Robot {
                fault: RobotFault::Breaks { .. },
            } => self.robot_breaks += 1,
            _ => {}
        }
    }
}

impl fmt::Display for Rejected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> = [
            (self.stability, "stability"),
            (self.robot_breaks, "robot: the press breaks the structure"),
            (self.robot_no_room, "robot: no room for the gripper"),
            (
                self.step_limit,
                "partial builds the step limit could not finish",
            ),
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{n}× {what}"))
        .collect();
        f.write_str(&parts.join(", "))
    }
}

/// A proof that no plan exists.
#[derive(Debug, Clone, PartialEq)]
pub enum Impossibility {
    /// No brick left in the inventory fits the target around this voxel.
    UncoverableVoxel(Cell),
    /// No brick that covers this voxel can ever be linked to the base plate
    /// through knob connections (side contacts carry no weight).
    Unanchorable(Cell),
    /// The whole inventory covers fewer studs than the target has voxels.
    NotEnoughBricks {
        /// Studs of the whole inventory.
        studs: u64,
        /// Voxels of the target.
        voxels: usize,
    },
    /// Even the largest bricks need more steps than allowed.
    TooFewSteps {
        /// A lower bound on the steps needed.
        needed: usize,
        /// The limit.
        max_steps: usize,
    },
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlanError::TimeLimit {
                best_covered,
                target,
                nodes,
                rejected,
                ..
            } => {
                write!(
                    f,
                    "time limit reached after {nodes} search nodes (best partial build covered {best_covered} of {target} voxels)"
                )?;
                if *rejected != Rejected::default() {
                    write!(f, "; steps turned down on the way: {rejected}")?;
                }
                Ok(())
            }
            PlanError::Impossible(Impossibility::UncoverableVoxel(c)) => write!(
                f,
                "impossible: no brick in the inventory fits the target around voxel {c:?}"
            ),
            PlanError::Impossible(Impossibility::Unanchorable(c)) => write!(
                f,
                "impossible: no brick covering voxel {c:?} can ever be linked to the base plate through studs (side contacts carry no weight)"
            ),
            PlanError::Impossible(Impossibility::NotEnoughBricks { studs, voxels }) => write!(
                f,
                "impossible: the inventory's bricks hold {studs} studs, fewer than the target's {voxels} voxels"
            ),
            PlanError::Impossible(Impossibility::TooFewSteps { needed, max_steps }) => write!(
                f,
                "impossible: the target needs at least {needed} steps, over the step limit of {max_steps}"
            ),
            PlanError::PolicyStuck { why, .. } => write!(f, "the policy got stuck: {why}"),
            PlanError::Exhausted { nodes, rejected } => {
                write!(
                    f,
                    "no plan found: the search exhausted its {nodes} nodes without a valid sequence"
                )?;
                if *rejected != Rejected::default() {
                    write!(f, "; steps turned down on the way: {rejected}")?;
                }
                Ok(())
            }
        }
    }
}

/// A learnt ranking of candidates: the search planner tries higher scores
/// first. Implemented by a trained generalist policy (its logits), so the
/// planner knows no network.
pub trait Prior: fmt::Debug + Send + Sync {
    /// One score per candidate of `state`, in order.
    fn scores(&self, state: &BuildState, cands: &[Placement]) -> Vec<f32>;
}

/// A planner maps a start state to a plan.
pub trait Planner {
    /// Plans from `start` within `budget`.
    fn plan(
        &mut self,
        start: BuildState,
        budget: &mut dyn Budget,
    ) -> Result<PlanOutcome, PlanError>;
}

/// The planners brickplan offers, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlannerKind {
    /// [`search::SearchPlanner`]: training-free depth-first search.
    Search,
    /// [`mcts::MctsPlanner`]: the paper's MCTS baseline.
    Mcts,
}

impl PlannerKind {
    /// Every planner.
    pub const ALL: [PlannerKind; 2] = [PlannerKind::Search, PlannerKind::Mcts];

    /// The planner's name.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Search => "search",
            PlannerKind::Mcts => "mcts",
        }
    }

    /// A planner of this kind with `mask` and `seed` (MCTS with `iterations`
    /// rollouts per decision).
    pub fn build(self, mask: crate::mask::Mask, seed: u64, iterations: u32) -> Box<dyn Planner> {
        match self {
            PlannerKind::Search => Box::new(search::SearchPlanner::new(mask, seed)),
            PlannerKind::Mcts => {
                let mut p = mcts::MctsPlanner::new(mask, seed);
                p.iterations = iterations.max(1);
                Box::new(p)
            }
        }
    }
}

impl fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PlannerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "search" => Ok(PlannerKind::Search),
            "mcts" => Ok(PlannerKind::Mcts),
            "policy" => Err(
                "planner \"policy\" needs a trained policy: `--policy POLICY.json` on the command line, `policy_id` in the API"
                    .into(),
            ),
            _ => Err(format!("unknown planner {s:?} (expected search or mcts)")),
        }
    }
}
