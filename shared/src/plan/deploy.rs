//! A trained policy as a planner: deployment by maximum likelihood over the
//! masked distribution (see [`crate::learn::rollout::deploy`]).

use super::{Budget, PlanError, PlanOutcome, Planner};
use crate::env::BuildState;
use crate::learn::network::Policy;
use crate::learn::rollout::deploy;
use crate::mask::{check_plan, Mask};
use crate::stability::Analyzer;

/// Plans by following a trained network's most likely valid action.
#[derive(Debug, Clone)]
pub struct PolicyPlanner {
    /// The network (the paper's is built for the shape's workspace).
    pub net: Policy,
    /// The mask that filters its actions; `None` deploys a vanilla-RL policy
    /// unfiltered (it fails at the first action the full mask rejects).
    pub mask: Option<Mask>,
}

impl Planner for PolicyPlanner {
    fn plan(
        &mut self,
        start: BuildState,
        _budget: &mut dyn Budget,
    ) -> Result<PlanOutcome, PlanError> {
        // One forward pass and one mask per step, at most `max_steps` steps:
        // bounded, so the budget is not asked.
        let steps = deploy(&self.net, &start, self.mask).map_err(|s| PlanError::PolicyStuck {
            why: s.why,
            partial: s.partial,
        })?;
        let n = steps.len();
        // The replay gives each step's weakest score (and the robot's grasp).
        let report = check_plan(
            start,
            &steps,
            self.mask.unwrap_or(Mask::Full),
            &Analyzer::new(),
        );
        let step_scores = report.steps.iter().map(|s| s.max_score).collect();
        let manipulations = report.steps.iter().map(|s| s.manipulation).collect();
        Ok(PlanOutcome {
            steps,
            step_scores,
            manipulations,
            nodes: n as u64,
            lp_solves: 0,
        })
    }
}
