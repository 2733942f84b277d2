//! Proximal policy optimisation with invalid-action masking: the rollout
//! buffer, generalised advantage estimation, and the clipped-surrogate update
//! with value loss and entropy bonus. The mask enters as each step's list of
//! valid actions; the softmax runs over those only, so the gradient is the
//! policy gradient of the masked policy (Huang & Ontañón, "A Closer Look at
//! Invalid Action Masking in Policy Gradient Algorithms").
//!
//! Rollouts are collected by the caller (the backend steps several
//! environments on threads); this module is pure computation.

use crate::rng::Rng;

use super::network::Network;
use super::nn::Adam;
use super::paper_net::masked_softmax;

/// The paper's hyper-parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PpoConfig {
    /// Environment steps per update (over all environments).
    pub steps_per_update: usize,
    /// Minibatch size.
    pub batch: usize,
    /// Passes over the rollout per update.
    pub epochs: usize,
    /// Entropy bonus coefficient.
    pub entropy: f32,
    /// GAE λ.
    pub lambda: f32,
    /// Discount γ.
    pub gamma: f32,
    /// Surrogate clip range.
    pub clip: f32,
    /// Value-loss coefficient.
    pub value_coef: f32,
    /// Adam learning rate.
    pub lr: f32,
    /// Largest global gradient norm (clipped above).
    pub max_grad_norm: f32,
    /// Environments stepped in parallel.
    pub envs: usize,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            steps_per_update: 256,
            batch: 32,
            epochs: 4,
            entropy: super::network::PAPER_ENTROPY,
            lambda: 0.95,
            gamma: 0.95,
            clip: 0.5,
            value_coef: 1.0,
            lr: 3e-4,
            max_grad_norm: 0.5,
            envs: 16,
        }
    }
}

/// One environment step as the learner sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The observation.
    pub obs: Vec<f32>,
    /// The actions the mask allows (all of them without a mask).
    pub valid: Vec<u32>,
    /// The action taken.
    pub action: u32,
    /// Its log-probability under the policy that took it.
    pub logp: f32,
    /// The value estimate.
    pub value: f32,
    /// The reward received.
    pub reward: f32,
    /// Whether the episode ended with this step.
    pub done: bool,
}

/// A run of consecutive steps of one environment, and the value estimate of
/// the state after its last step (0 when that step ended the episode).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Steps in order.
    pub steps: Vec<Step>,
    /// Value of the state after the last step, when it did not end the episode.
    pub bootstrap: f32,
}

/// Advantages and returns of `t` by GAE(γ, λ).
pub fn gae(t: &Trajectory, gamma: f32, lambda: f32) -> (Vec<f32>, Vec<f32>) {
    let n = t.steps.len();
    let mut adv = vec![0.0; n];
    let mut next_value = t.bootstrap;
    let mut running = 0.0;
    for i in (0..n).rev() {
        let s = &t.steps[i];
        let (nv, carry) = if s.done {
            (0.0, 0.0)
        } else {
            (next_value, running)
        };
        let delta = s.reward + gamma * nv - s.value;
        running = delta + gamma * lambda * carry;
        adv[i] = running;
        next_value = s.value;
    }
    let ret = adv.iter().zip(&t.steps).map(|(a, s)| a + s.value).collect();
    (adv, ret)
}

/// What an update measured.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UpdateStats {
    /// Mean clipped-surrogate policy loss.
    pub policy_loss: f32,
    /// Mean value loss.
    pub value_loss: f32,
    /// Mean entropy of the masked policy.
    pub entropy: f32,
    /// Share of samples whose ratio was clipped.
    pub clip_fraction: f32,
}

/// One PPO update of `net` on `rollout` (several epochs of shuffled
/// minibatches).
pub fn update<N: Network>(
    net: &mut N,
    opt: &mut Adam,
    cfg: &PpoConfig,
    rollout: &[Trajectory],
    rng: &mut Rng,
) -> UpdateStats {
    let mut samples: Vec<(&Step, f32, f32)> = Vec::new();
    for t in rollout {
        let (adv, ret) = gae(t, cfg.gamma, cfg.lambda);
        for (i, s) in t.steps.iter().enumerate() {
            samples.push((s, adv[i], ret[i]));
        }
    }
    let n = samples.len();
    if n == 0 {
        return UpdateStats::default();
    }
    let mut order: Vec<usize> = (0..n).collect();
    let mut stats = UpdateStats::default();
    let mut counted = 0usize;
    for _ in 0..cfg.epochs {
        rng.shuffle(&mut order);
        for chunk in order.chunks(cfg.batch.max(1)) {
            let b = chunk.len();
            let obs: Vec<&[f32]> = chunk.iter().map(|&i| &samples[i].0.obs[..]).collect();
            let f = net.forward(&obs);
            // Advantages normalised within the minibatch.
            let advs: Vec<f32> = chunk.iter().map(|&i| samples[i].1).collect();
            let mean = advs.iter().sum::<f32>() / b as f32;
            let var = advs.iter().map(|a| (a - mean) * (a - mean)).sum::<f32>() / b as f32;
            let std = var.sqrt().max(1e-6);
            let mut dlogits = vec![0.0f32; f.logits.len()];
            let mut dvalues = vec![0.0f32; b];
            for (j, &i) in chunk.iter().enumerate() {
                let (s, _, ret) = samples[i];
                let adv = if b > 1 {
                    (advs[j] - mean) / std
                } else {
                    advs[j]
                };
                let l = f.logits_of(j);
                let (p, lse) = masked_softmax(l, &s.valid);
                let logp = l[s.action as usize] - lse;
                let ratio = (logp - s.logp).exp();
                let surr1 = ratio * adv;
                let surr2 = ratio.clamp(1.0 - cfg.clip, 1.0 + cfg.clip) * adv;
                let clipped = surr2 < surr1;
                // d(−min(surr1, surr2))/d logp: the unclipped branch only.
                let g_logp = if clipped { 0.0 } else { -ratio * adv };
                let entropy: f32 = -p
                    .iter()
                    .filter(|&&q| q > 0.0)
                    .map(|&q| q * q.ln())
                    .sum::<f32>();
                let dl = &mut dlogits[f.offsets[j]..f.offsets[j + 1]];
                for (k, &a) in s.valid.iter().enumerate() {
                    let pk = p[k];
                    let onehot = if a == s.action { 1.0 } else { 0.0 };
                    let mut g = g_logp * (onehot - pk);
                    // −c·H: dH/dl_k = −p_k (ln p_k + H).
                    if pk > 0.0 {
                        g += cfg.entropy * pk * (pk.ln() + entropy);
                    }
                    dl[a as usize] = g / b as f32;
                }
                let dv = f.values[j] - ret;
                dvalues[j] = cfg.value_coef * dv / b as f32;
                stats.policy_loss += -surr1.min(surr2);
                stats.value_loss += 0.5 * dv * dv;
                stats.entropy += entropy;
                stats.clip_fraction += f32::from(u8::from((ratio - 1.0).abs() > cfg.clip));
                counted += 1;
            }
            net.backward(&f.acts, &dlogits, &dvalues);
            let mut params = net.params();
            opt.step(&mut params, cfg.max_grad_norm);
        }
    }
    let c = counted.max(1) as f32;
    UpdateStats {
        policy_loss: stats.policy_loss / c,
        value_loss: stats.value_loss / c,
        entropy: stats.entropy / c,
        clip_fraction: stats.clip_fraction / c,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Dims;
    use crate::learn::paper_net::{sample, PaperNet};

    fn step(reward: f32, value: f32, done: bool) -> Step {
        Step {
            obs: Vec::new(),
            valid: vec![0],
            action: 0,
            logp: 0.0,
            value,
            reward,
            done,
        }
    }

    #[test]
    fn gae_with_lambda_one_is_the_discounted_return() {
        let t = Trajectory {
            steps: vec![
                step(1.0, 0.0, false),
                step(0.0, 0.0, false),
                step(2.0, 0.0, true),
            ],
            bootstrap: 5.0,
        };
        let (adv, ret) = gae(&t, 0.5, 1.0);
        assert!(
            (ret[2] - 2.0).abs() < 1e-6,
            "the episode ends: no bootstrap"
        );
        assert!((ret[1] - 1.0).abs() < 1e-6);
        assert!((ret[0] - 1.5).abs() < 1e-6);
        assert_eq!(adv, ret, "zero values");
        // Without an end, the bootstrap value counts.
        let open = Trajectory {
            steps: vec![step(0.0, 0.0, false)],
            bootstrap: 4.0,
        };
        assert!((gae(&open, 0.5, 0.95).1[0] - 2.0).abs() < 1e-6);
    }

    /// A one-step bandit on a tiny workspace: action 3 pays 1, the others 0,
    /// action 5 is masked out. PPO moves the masked policy to action 3 and
    /// never samples action 5.
    #[test]
    fn ppo_learns_a_masked_bandit() {
        let d = Dims::new(2, 2, 1).unwrap();
        let actions = 8;
        let mut net = PaperNet::new(d, actions, 3);
        let cfg = PpoConfig {
            lr: 3e-3,
            entropy: 0.0,
            ..PpoConfig::default()
        };
        let mut opt = Adam::new(cfg.lr);
        let mut rng = Rng::new(9);
        let obs = vec![1.0; crate::learn::paper_net::observation_len(d)];
        let valid: Vec<u32> = (0..actions as u32).filter(|&a| a != 5).collect();
        let prob_of_best = |net: &PaperNet| {
            let (l, _, _) = net.forward(&obs, 1);
            let (p, _) = masked_softmax(&l, &valid);
            p[valid.iter().position(|&a| a == 3).unwrap()]
        };
        let before = prob_of_best(&net);
        for _ in 0..15 {
            let (l, v, _) = net.forward(&obs, 1);
            let mut traj = Trajectory::default();
            for _ in 0..64 {
                let (a, logp) = sample(&l, &valid, rng.unit());
                assert_ne!(a, 5, "a masked action is never sampled");
                traj.steps.push(Step {
                    obs: obs.clone(),
                    valid: valid.clone(),
                    action: a,
                    logp,
                    value: v[0],
                    reward: f32::from(u8::from(a == 3)),
                    done: true,
                });
            }
            update(&mut net, &mut opt, &cfg, &[traj], &mut rng);
        }
        let after = prob_of_best(&net);
        assert!(before < 0.2 && after > 0.8, "p(best) {before} → {after}");
    }
}
