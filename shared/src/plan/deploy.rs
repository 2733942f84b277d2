//! A trained policy as a planner: deployment by maximum likelihood over the
//! masked distribution, then by sampling it (see
//! [`crate::learn::rollout::deploy_tries`]). A paper
//! network trained on a target's box ([`crate::learn::crop`]) deploys on the
//! target moved into a box of its size, and its plan is moved back.

use super::{Budget, PlanError, PlanOutcome, Planner, Prior};
use crate::env::BuildState;
use crate::learn::crop::Crop;
use crate::learn::network::{GeneralistNet, Network, Policy};
use crate::learn::rollout::{deploy_tries, DEPLOY_TRIES};
use crate::mask::{check_plan, Mask};
use crate::stability::Analyzer;

/// A trained generalist ranks the search planner's candidates by its
/// logits (the planner knows only [`Prior`]).
impl Prior for GeneralistNet {
    fn scores(&self, state: &BuildState, cands: &[crate::placement::Placement]) -> Vec<f32> {
        let mut obs = Vec::new();
        self.observe(state, cands, &mut obs);
        self.forward(&[&obs]).logits
    }
}

/// Plans by following a trained network's most likely valid action, then
/// (while that fails) rollouts drawn from its masked distribution.
#[derive(Debug, Clone)]
pub struct PolicyPlanner {
    /// The network (the paper's is built for one workspace: the shape's, or
    /// a box the shape's bounding box fits in).
    pub net: Policy,
    /// The mask that filters its actions; `None` deploys a vanilla-RL policy
    /// unfiltered (it fails at the first action the full mask rejects).
    pub mask: Option<Mask>,
    /// Sampled rollouts after the most likely one fails (0: maximum
    /// likelihood only).
    pub tries: u32,
    /// Pass by actions after which the target can no longer be completed
    /// (the dead-end lookahead, beyond the paper; see [`deploy_tries`]).
    pub lookahead: bool,
}

impl PolicyPlanner {
    /// The planner of `net` under `mask`, with [`DEPLOY_TRIES`] sampled
    /// rollouts (training's early stop deploys the same way).
    pub fn new(net: Policy, mask: Option<Mask>) -> Self {
        PolicyPlanner {
            net,
            mask,
            tries: DEPLOY_TRIES,
            lookahead: false,
        }
    }
}

impl Planner for PolicyPlanner {
    fn plan(
        &mut self,
        start: BuildState,
        _budget: &mut dyn Budget,
    ) -> Result<PlanOutcome, PlanError> {
        // A paper network of another workspace: the target moved into a box
        // of the network's size.
        let crop = match &self.net {
            Policy::Paper(n) if n.dims != start.target.dims() => {
                let d = n.dims;
                let stuck = |why: String| PlanError::PolicyStuck {
                    why,
                    partial: Vec::new(),
                };
                let crop = Crop::fitting(&start.target, d).ok_or_else(|| {
                    stuck(format!(
                        "the shape's bounding box does not fit the {}×{}×{} box the policy was \
                         trained on",
                        d.x, d.y, d.z
                    ))
                })?;
                let state = crop.state(&start).map_err(|e| stuck(e.to_string()))?;
                Some((crop, state))
            }
            _ => None,
        };
        let back = |steps: Vec<crate::placement::Placement>| -> Vec<_> {
            match &crop {
                Some((c, _)) => steps.into_iter().map(|p| c.back(p)).collect(),
                None => steps,
            }
        };
        let from = crop.as_ref().map_or(&start, |c| &c.1);
        // One forward pass and one mask per step, at most `max_steps` steps
        // a rollout, `tries + 1` rollouts: bounded, so the budget is not
        // asked.
        let steps =
            deploy_tries(&self.net, from, self.mask, self.tries, self.lookahead).map_err(|s| {
                PlanError::PolicyStuck {
                    why: s.why,
                    partial: back(s.partial),
                }
            })?;
        let steps = back(steps);
        let n = steps.len();
        // The replay in the workspace gives each step's weakest score (and
        // the robot's grasp), and holds a cropped plan to the workspace's
        // mask.
        let report = check_plan(
            start,
            &steps,
            self.mask.unwrap_or(Mask::Full),
            &Analyzer::new(),
        );
        if let (Some(fault), Some(_)) = (&report.fault, &crop) {
            return Err(PlanError::PolicyStuck {
                why: format!("the plan of the cropped workspace fails in the shape's: {fault}"),
                partial: steps,
            });
        }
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
