//! Warm start by imitation (beyond the paper): before PPO, a network learns
//! to pick the placements of plans a teacher found (the training-free search
//! planner, under the same mask), by cross-entropy over the mask's
//! candidates. PPO then fine-tunes the imitating policy on its own rollouts.
//!
//! Data enters as start states with their plans; it leaves as updated
//! weights. Nothing here reads files or clocks.

use crate::env::BuildState;
use crate::mask::Mask;
use crate::placement::Placement;
use crate::rng::Rng;

use super::network::Network;
use super::nn::Adam;
use super::paper_net::masked_softmax;
use super::rollout::cheap_candidates;

/// One demonstrated decision: the observation, the candidates' action ids
/// and the teacher's.
#[derive(Debug, Clone, PartialEq)]
pub struct Demo {
    /// The network's observation of the state.
    pub obs: Vec<f32>,
    /// Action ids of the mask's cheap candidates.
    pub valid: Vec<u32>,
    /// The teacher's action id.
    pub action: u32,
}

/// The decisions of `plan` from `start` as `net` observes them: at each step
/// the mask's cheap candidates and the plan's placement among them. A step
/// whose placement is not a candidate (the plan breaks the mask there) ends
/// the demonstration.
pub fn demonstrations<N: Network>(
    net: &N,
    start: &BuildState,
    plan: &[Placement],
    mask: Mask,
) -> Vec<Demo> {
    let mut state = start.clone();
    let mut demos = Vec::with_capacity(plan.len());
    for p in plan {
        let cands = cheap_candidates(&state, mask);
        let Some(k) = cands.iter().position(|c| c == p) else {
            break;
        };
        let mut obs = Vec::new();
        net.observe(&state, &cands, &mut obs);
        let valid = net.action_ids(&state, &cands);
        demos.push(Demo {
            obs,
            action: valid[k],
            valid,
        });
        state.apply(*p);
    }
    demos
}

/// The mean cross-entropy of `net` on `demos` (the teacher's action's
/// negative log-probability under the masked softmax).
pub fn imitation_loss<N: Network>(net: &N, demos: &[Demo]) -> f32 {
    if demos.is_empty() {
        return 0.0;
    }
    let mut total = 0.0;
    for chunk in demos.chunks(64) {
        let obs: Vec<&[f32]> = chunk.iter().map(|d| &d.obs[..]).collect();
        let f = net.forward(&obs);
        for (j, d) in chunk.iter().enumerate() {
            let l = f.logits_of(j);
            let (_, lse) = masked_softmax(l, &d.valid);
            total += lse - l[d.action as usize];
        }
    }
    total / demos.len() as f32
}

/// One epoch of cross-entropy training on shuffled minibatches of `batch`
/// demonstrations; the value head is left alone.
pub fn imitate_epoch<N: Network>(
    net: &mut N,
    opt: &mut Adam,
    demos: &[Demo],
    batch: usize,
    max_grad_norm: f32,
    rng: &mut Rng,
) {
    let mut order: Vec<usize> = (0..demos.len()).collect();
    rng.shuffle(&mut order);
    for chunk in order.chunks(batch.max(1)) {
        let obs: Vec<&[f32]> = chunk.iter().map(|&i| &demos[i].obs[..]).collect();
        let f = net.forward(&obs);
        let b = chunk.len() as f32;
        let mut dlogits = vec![0.0f32; f.logits.len()];
        for (j, &i) in chunk.iter().enumerate() {
            let d = &demos[i];
            let (p, _) = masked_softmax(f.logits_of(j), &d.valid);
            let dl = &mut dlogits[f.offsets[j]..f.offsets[j + 1]];
            for (k, &a) in d.valid.iter().enumerate() {
                let onehot = if a == d.action { 1.0 } else { 0.0 };
                dl[a as usize] = (p[k] - onehot) / b;
            }
        }
        let dvalues = vec![0.0f32; chunk.len()];
        net.backward(&f.acts, &dlogits, &dvalues);
        let mut params = net.params();
        opt.step(&mut params, max_grad_norm);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::{Inventory, Library};
    use crate::learn::network::GeneralistNet;
    use crate::learn::rollout::deploy;
    use crate::plan::search::SearchPlanner;
    use crate::plan::{NodeBudget, Planner};

    /// The generalist imitates the search planner's plans for a few shapes
    /// until its own deployment builds them, which it did not before.
    #[test]
    fn imitating_the_search_planner_lowers_the_loss_and_builds_the_shapes() {
        let lib = Library::standard();
        let shapes: Vec<BuildState> = [
            include_str!("../../../assets/benchmarks/selfsup/selfsup_045.shape.json"),
            include_str!("../../../assets/benchmarks/selfsup/selfsup_004.shape.json"),
            include_str!("../../../assets/benchmarks/selfsup/selfsup_011.shape.json"),
        ]
        .iter()
        .map(|t| {
            let shape =
                crate::format::shape::read_shape(&crate::format::parse(t).unwrap(), &lib).unwrap();
            BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 60)
        })
        .collect();
        let mut net = GeneralistNet::new(2);
        let mut demos = Vec::new();
        for s in &shapes {
            let plan = SearchPlanner::new(Mask::Full, 0)
                .plan(s.clone(), &mut NodeBudget(100_000))
                .unwrap()
                .steps;
            let d = demonstrations(&net, s, &plan, Mask::Full);
            assert_eq!(
                d.len(),
                plan.len(),
                "every step of a valid plan is a candidate"
            );
            demos.extend(d);
        }
        let built_before = shapes
            .iter()
            .filter(|s| deploy(&net, s, Some(Mask::Full)).is_ok())
            .count();
        assert!(
            built_before < shapes.len(),
            "the untrained net already builds them"
        );
        let before = imitation_loss(&net, &demos);
        let mut opt = Adam::new(3e-3);
        let mut rng = Rng::new(1);
        for _ in 0..60 {
            imitate_epoch(&mut net, &mut opt, &demos, 16, 0.5, &mut rng);
        }
        let after = imitation_loss(&net, &demos);
        assert!(after < 0.5 * before, "loss {before} → {after}");
        let built = shapes
            .iter()
            .filter(|s| deploy(&net, s, Some(Mask::Full)).is_ok())
            .count();
        assert_eq!(built, shapes.len(), "loss {before} → {after}");
    }
}
