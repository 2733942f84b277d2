//! `brickplan train`: PPO with the action mask on one shape, environments
//! stepped on threads (one per environment, sharing the network read-only),
//! the update on the calling thread. After each update the policy is
//! deployed by maximum likelihood; training stops early once that builds the
//! shape. The reward curve is one row per update.

use std::time::Instant;

use brickplan_shared::env::State;
use brickplan_shared::learn::nn::Adam;
use brickplan_shared::learn::policy::PaperNet;
use brickplan_shared::learn::ppo::{update, PpoConfig, Trajectory, UpdateStats};
use brickplan_shared::learn::rollout::{collect_batch, deploy, Env, MaskMode};
use brickplan_shared::mask::Mask;
use brickplan_shared::placement::Placement;
use brickplan_shared::rng::{mix, Rng};

/// What to train.
#[derive(Debug, Clone)]
pub struct TrainSettings {
    /// The mask filtering the policy; `None` is vanilla RL.
    pub mask: Option<Mask>,
    /// Environment steps at most.
    pub max_steps: u64,
    /// Seed of the initial weights and the sampling.
    pub seed: u64,
    /// PPO's hyper-parameters.
    pub ppo: PpoConfig,
    /// Stop once deployment builds the shape.
    pub stop_when_built: bool,
    /// S on every candidate (`Exact`) or on the drawn action (`Lazy`).
    pub mode: MaskMode,
    /// Threads stepping the environments.
    pub threads: usize,
}

/// One row of the reward curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// Updates so far.
    pub update: u32,
    /// Environment steps so far.
    pub env_steps: u64,
    /// Seconds since training began.
    pub seconds: f64,
    /// Mean return of the episodes that ended during this update's rollout.
    pub mean_return: f32,
    /// Episodes that ended during the rollout.
    pub episodes: u32,
    /// Of those, episodes that built the whole shape.
    pub completed: u32,
    /// The update's losses and entropy.
    pub stats: UpdateStats,
    /// Whether deployment (greedy) builds the shape after this update.
    pub deploys: bool,
    /// Seconds of this update spent stepping the environments, in the PPO
    /// update, and deploying.
    pub timing: [f64; 3],
}

/// The CSV header of the reward curve.
pub const CURVE_HEADER: &str =
    "update,env_steps,seconds,mean_return,episodes,completed,policy_loss,value_loss,entropy,clip_fraction,deploys,rollout_s,update_s,deploy_s";

impl CurvePoint {
    /// The point as JSON (for job events).
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "update": self.update,
            "env_steps": self.env_steps,
            "seconds": self.seconds,
            "mean_return": self.mean_return,
            "episodes": self.episodes,
            "completed": self.completed,
            "policy_loss": self.stats.policy_loss,
            "value_loss": self.stats.value_loss,
            "entropy": self.stats.entropy,
            "deploys": self.deploys,
        })
    }

    /// The point as a CSV row.
    pub fn csv(&self) -> String {
        format!(
            "{},{},{:.3},{:.5},{},{},{:.5},{:.5},{:.5},{:.4},{},{:.3},{:.3},{:.3}",
            self.update,
            self.env_steps,
            self.seconds,
            self.mean_return,
            self.episodes,
            self.completed,
            self.stats.policy_loss,
            self.stats.value_loss,
            self.stats.entropy,
            self.stats.clip_fraction,
            u8::from(self.deploys),
            self.timing[0],
            self.timing[1],
            self.timing[2]
        )
    }
}

/// The trained network and its curve.
#[derive(Debug)]
pub struct Trained {
    /// The network.
    pub net: PaperNet,
    /// One point per update.
    pub curve: Vec<CurvePoint>,
    /// Environment steps taken.
    pub env_steps: u64,
    /// Whether deployment builds the shape.
    pub builds: bool,
}

/// Trains a paper network on `start`; `on_point` hears every curve point
/// (for a progress bar or an event stream) and may stop training by
/// returning `false`.
pub fn train(
    start: &State,
    s: &TrainSettings,
    on_point: &mut dyn FnMut(&CurvePoint) -> bool,
) -> Trained {
    let dims = start.target.dims();
    let actions = Placement::action_count(&start.library, dims);
    let mut net = PaperNet::new(dims, actions, s.seed);
    let mut opt = Adam::new(s.ppo.lr);
    let envs_n = s.ppo.envs.max(1);
    let mut envs: Vec<Env> = (0..envs_n)
        .map(|_| Env::new(start.clone(), s.mask))
        .collect();
    // One thread per core, each stepping its share of the environments in
    // lockstep (batched forward passes).
    let threads = s.threads.clamp(1, envs_n);
    let mut rngs: Vec<Rng> = (0..threads)
        .map(|i| Rng::new(mix(s.seed ^ (i as u64 + 1))))
        .collect();
    let mut update_rng = Rng::new(mix(s.seed ^ 0xA5A5));
    let deploy_mask = s.mask.unwrap_or(Mask::Full);
    let per_env = s.ppo.steps_per_update.div_ceil(envs_n).max(1);
    let began = Instant::now();
    let mut curve = Vec::new();
    let mut env_steps = 0u64;
    let mut builds = false;
    for u in 1u32.. {
        if env_steps >= s.max_steps {
            break;
        }
        let t0 = Instant::now();
        let rollout: Vec<Trajectory> = std::thread::scope(|scope| {
            let net = &net;
            let per_thread = envs.len().div_ceil(rngs.len());
            let handles: Vec<_> = envs
                .chunks_mut(per_thread)
                .zip(rngs.iter_mut())
                .map(|(group, rng)| scope.spawn(move || collect_batch(group, net, per_env, rng)))
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().expect("an environment thread panicked"))
                .collect()
        });
        env_steps += rollout.iter().map(|t| t.steps.len() as u64).sum::<u64>();
        let t1 = Instant::now();
        let stats = update(&mut net, &mut opt, &s.ppo, &rollout, &mut update_rng);
        let t2 = Instant::now();
        let mut returns = Vec::new();
        let mut completed = 0;
        for e in &mut envs {
            returns.append(&mut e.returns);
            completed += std::mem::take(&mut e.completed);
        }
        builds = deploy(&net, start, deploy_mask).is_ok();
        let t3 = Instant::now();
        let point = CurvePoint {
            update: u,
            env_steps,
            seconds: began.elapsed().as_secs_f64(),
            mean_return: if returns.is_empty() {
                0.0
            } else {
                returns.iter().sum::<f32>() / returns.len() as f32
            },
            episodes: returns.len() as u32,
            completed,
            stats,
            deploys: builds,
            timing: [
                (t1 - t0).as_secs_f64(),
                (t2 - t1).as_secs_f64(),
                (t3 - t2).as_secs_f64(),
            ],
        };
        curve.push(point);
        if !on_point(&point) || (builds && s.stop_when_built) {
            break;
        }
    }
    Trained {
        net,
        curve,
        env_steps,
        builds,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brickplan_shared::brick::{Inventory, Library};
    use brickplan_shared::grid::{Dims, Shape};

    #[test]
    fn training_stops_once_deployment_builds_and_the_curve_counts_steps() {
        let lib = Library::standard();
        let d = Dims::new(2, 2, 2, "size").unwrap();
        let cells: Vec<[u32; 3]> = (0..8).map(|i| d.cell(i)).collect();
        let start = State::new(
            lib.clone(),
            Shape::new("cube", d, &cells).unwrap(),
            Inventory::paper(&lib),
            8,
        );
        let s = TrainSettings {
            mask: Some(Mask::Full),
            max_steps: 256 * 40,
            seed: 1,
            ppo: PpoConfig::default(),
            stop_when_built: true,
            mode: MaskMode::Lazy,
            threads: 2,
        };
        let mut heard = 0;
        let t = train(&start, &s, &mut |_| {
            heard += 1;
            true
        });
        assert!(t.builds, "{:?}", t.curve.last());
        assert_eq!(heard, t.curve.len());
        assert_eq!(t.curve.last().unwrap().env_steps, t.env_steps);
        assert!(t.curve.windows(2).all(|w| w[0].env_steps < w[1].env_steps));
        assert_eq!(
            t.curve[0].csv().split(',').count(),
            CURVE_HEADER.split(',').count()
        );
        // Asked to stop, it stops after the first update.
        let t = train(
            &start,
            &TrainSettings {
                stop_when_built: false,
                ..s
            },
            &mut |_| false,
        );
        assert_eq!(t.curve.len(), 1);
    }
}
