//! `brickplan train`: PPO with the action mask on one shape (the paper
//! network, over the target's bounding box: `learn::crop`) or a set of
//! shapes (the generalist, each episode on a shape drawn at random),
//! environments stepped in lockstep batches on threads (sharing the network
//! read-only), the update on the calling thread. After each update the
//! policy is deployed as the policy planner deploys it (by maximum
//! likelihood, then sampled rollouts) on the probe shapes (the first few of
//! the set); training stops early once that builds them all. The reward
//! curve is one row per update.

use std::time::Instant;

use brickplan_shared::brick::Library;
use brickplan_shared::env::BuildState;
use brickplan_shared::format::policy::PolicyMeta;
use brickplan_shared::learn::crop::{croppable, Crop};
use brickplan_shared::learn::imitate::{demonstrations, imitate_epoch, imitation_loss};
use brickplan_shared::learn::network::{GeneralistNet, Policy};
use brickplan_shared::learn::nn::Adam;
use brickplan_shared::learn::paper_net::PaperNet;
use brickplan_shared::learn::ppo::{update, PpoConfig, Trajectory, UpdateStats};
use brickplan_shared::learn::rollout::{collect_batch, deploy_tries, Env, MaskMode, DEPLOY_TRIES};
use brickplan_shared::mask::Mask;
use brickplan_shared::placement::Placement;
use brickplan_shared::plan::search::SearchPlanner;
use brickplan_shared::plan::{NodeBudget, Planner};
use brickplan_shared::rng::{mix, Rng};

/// Shapes deployment is tried on after each update (the first of the set).
pub const PROBES: usize = 8;
/// Updates between deployments on a set's probes.
pub const PROBE_EVERY: u32 = 5;

pub use brickplan_shared::learn::network::NetworkKind;

/// What to train.
#[derive(Debug, Clone)]
pub struct TrainSettings {
    /// The network.
    pub network: NetworkKind,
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
    /// Extra reward for completing a shape (0: the paper's reward).
    pub completion_bonus: f32,
    /// Epochs of imitating the search planner's plans before PPO (0: none;
    /// needs a mask, the teacher's).
    pub warm_start_epochs: usize,
    /// Sampled rollouts of the deployment that decides the early stop (as
    /// the policy planner that will deploy it has: `PolicyPlanner::tries`).
    pub deploy_tries: u32,
    /// The dead-end lookahead (beyond the paper): training's draws and that
    /// deployment also mask out every action after which some voxel can no
    /// longer be filled (`Env::lookahead`, `PolicyPlanner::lookahead`), so the
    /// policy learns in the MDP it is deployed in.
    pub lookahead: bool,
}

impl TrainSettings {
    /// The settings a training request gets unless it says otherwise (the
    /// CLI's `train` and the API's training jobs both start here): the
    /// network's entropy and completion bonus, PPO's defaults, no warm
    /// start, S on the drawn action, an early stop once the policy builds
    /// the shape, a thread per core.
    pub fn new(network: NetworkKind, mask: Option<Mask>, max_steps: u64, seed: u64) -> Self {
        TrainSettings {
            network,
            mask,
            max_steps,
            seed,
            ppo: PpoConfig {
                entropy: network.default_entropy(),
                ..PpoConfig::default()
            },
            stop_when_built: true,
            mode: MaskMode::Lazy,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            completion_bonus: network.default_completion_bonus(),
            warm_start_epochs: 0,
            deploy_tries: DEPLOY_TRIES,
            lookahead: false,
        }
    }

    /// The metadata of the policy these settings trained on `shape` with
    /// `library`, after `trained_steps` environment steps.
    pub fn policy_meta(&self, shape: &str, library: &Library, trained_steps: u64) -> PolicyMeta {
        PolicyMeta {
            shape: shape.to_string(),
            library: library.bricks.iter().map(|b| b.id).collect(),
            mask: self.mask,
            trained_steps,
            lookahead: self.lookahead,
        }
    }
}

/// Search nodes the teacher may spend per shape of a warm start.
pub const TEACHER_NODES: u64 = 200_000;

/// What the warm start did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WarmStart {
    /// Shapes the teacher planned, of all.
    pub planned: [usize; 2],
    /// Demonstrated decisions.
    pub demos: usize,
    /// Imitation loss before and after.
    pub loss: [f32; 2],
    /// Seconds spent (teacher and imitation).
    pub seconds: f64,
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
    /// Whether deployment builds every probe shape after this update.
    pub deploys: bool,
    /// Probe shapes deployment builds, and probe shapes.
    pub deployed: [u32; 2],
    /// Seconds of this update spent stepping the environments, in the PPO
    /// update, and deploying.
    pub timing: [f64; 3],
}

/// The CSV header of the reward curve.
pub const CURVE_HEADER: &str =
    "update,env_steps,seconds,mean_return,episodes,completed,policy_loss,value_loss,entropy,clip_fraction,deploys,deployed,probes,rollout_s,update_s,deploy_s";

impl CurvePoint {
    /// The point as a typed document (for job events and results).
    pub fn doc(&self) -> brickplan_shared::format::doc::CurvePointDoc {
        brickplan_shared::format::doc::CurvePointDoc {
            update: self.update,
            env_steps: self.env_steps,
            seconds: self.seconds,
            mean_return: self.mean_return,
            episodes: self.episodes,
            completed: self.completed,
            policy_loss: self.stats.policy_loss,
            value_loss: self.stats.value_loss,
            entropy: self.stats.entropy,
            deploys: self.deploys,
            deployed: self.deployed[0],
            probes: self.deployed[1],
        }
    }

    /// The point as a CSV row.
    pub fn csv(&self) -> String {
        format!(
            "{},{},{:.3},{:.5},{},{},{:.5},{:.5},{:.5},{:.4},{},{},{},{:.3},{:.3},{:.3}",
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
            self.deployed[0],
            self.deployed[1],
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
    pub net: Policy,
    /// One point per update.
    pub curve: Vec<CurvePoint>,
    /// Environment steps taken.
    pub env_steps: u64,
    /// Whether deployment builds every probe shape.
    pub builds: bool,
    /// The warm start, when there was one.
    pub warm: Option<WarmStart>,
}

/// Why training cannot start.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TrainError {
    /// No shape to train on.
    #[error("no shape to train on")]
    NoShapes,
    /// The paper network is built for one workspace.
    #[error("the paper network serves one workspace: {0} has size {1:?}, the first shape {2:?} (train the generalist on sets of mixed sizes)")]
    MixedSizes(String, [u32; 3], [u32; 3]),
    /// A checkpoint that does not fit these settings.
    #[error("cannot resume: {0}")]
    Checkpoint(String),
}

/// Trains a network on `starts` (one shape for the paper network, or
/// shapes of one workspace size; any set for the generalist); `on_point`
/// hears every curve point (for a progress bar or an event stream) and may
/// stop training by returning `false`.
pub fn train(
    starts: &[BuildState],
    s: &TrainSettings,
    on_point: &mut dyn FnMut(&CurvePoint) -> bool,
) -> Result<Trained, TrainError> {
    train_from(starts, s, None, &mut |p, _| on_point(p))
}

/// Where an earlier run of the same training stopped: its network (a
/// checkpoint) and the environment steps it had taken.
#[derive(Debug, Clone)]
pub struct Resume {
    /// The network as it was.
    pub net: Policy,
    /// Environment steps taken before.
    pub env_steps: u64,
}

/// [`train`], resuming from `resume` when given (its network goes on
/// learning, its steps count against `s.max_steps`; the optimiser's moments
/// and the curve start afresh); `on_point` also sees the network, to write
/// checkpoints.
pub fn train_from(
    starts: &[BuildState],
    s: &TrainSettings,
    resume: Option<Resume>,
    on_point: &mut dyn FnMut(&CurvePoint, &mut Policy) -> bool,
) -> Result<Trained, TrainError> {
    // The paper network learns on the targets' boxes (every mask but the
    // robot's): its size follows the targets, not the workspace.
    let cropped: Vec<BuildState>;
    let starts = match s.network {
        NetworkKind::Paper if croppable(s.mask) => {
            let dims =
                Crop::union_dims(starts.iter().map(|o| &o.target)).ok_or(TrainError::NoShapes)?;
            cropped = starts
                .iter()
                .map(|o| {
                    Crop::fitting(&o.target, dims)
                        .and_then(|c| c.state(o).ok())
                        .expect("the union of the boxes holds each target")
                })
                .collect();
            &cropped[..]
        }
        _ => starts,
    };
    let first = starts.first().ok_or(TrainError::NoShapes)?;
    let dims = first.target.dims();
    let resumed_steps = resume.as_ref().map_or(0, |r| r.env_steps);
    let mut net = match (s.network, resume) {
        (_, Some(r)) => {
            if r.net.name() != s.network.name() {
                return Err(TrainError::Checkpoint(format!(
                    "the checkpoint is a {} network, not {}",
                    r.net.name(),
                    s.network.name()
                )));
            }
            if let Policy::Paper(p) = &r.net {
                let actions = Placement::action_count(&first.library, dims);
                if p.dims != dims || p.actions != actions {
                    return Err(TrainError::Checkpoint(format!(
                        "the checkpoint's network is for a {:?} workspace with {} actions, this shape's for {:?} with {actions}",
                        [p.dims.x, p.dims.y, p.dims.z],
                        p.actions,
                        [dims.x, dims.y, dims.z]
                    )));
                }
            }
            r.net
        }
        (NetworkKind::Paper, None) => {
            if let Some(o) = starts.iter().find(|o| o.target.dims() != dims) {
                let d = o.target.dims();
                return Err(TrainError::MixedSizes(
                    o.target.name.clone(),
                    [d.x, d.y, d.z],
                    [dims.x, dims.y, dims.z],
                ));
            }
            let actions = Placement::action_count(&first.library, dims);
            Policy::Paper(PaperNet::new(dims, actions, s.seed))
        }
        (NetworkKind::Generalist, None) => Policy::Generalist(GeneralistNet::new(s.seed)),
    };
    let probes = &starts[..starts.len().min(PROBES)];
    let mut opt = Adam::new(s.ppo.lr);
    let envs_n = s.ppo.envs.max(1);
    let shared: std::sync::Arc<[BuildState]> = starts.to_vec().into();
    let mut envs: Vec<Env> = (0..envs_n)
        .map(|i| {
            let mut e = Env::over(
                shared.clone(),
                s.mask,
                s.mode,
                mix(s.seed ^ (0xE0 + i as u64)),
            );
            e.completion_bonus = s.completion_bonus;
            e.lookahead = s.lookahead;
            e
        })
        .collect();
    // One shape is deployed after every update (training stops as soon as
    // it builds); a set's probes every few updates and after the last.
    let probe_every = if starts.len() == 1 { 1 } else { PROBE_EVERY };
    let mut built = 0u32;
    // One thread per core, each stepping its share of the environments in
    // lockstep (batched forward passes), with one memo of S checks.
    let threads = s.threads.clamp(1, envs_n);
    let per_thread = envs.len().div_ceil(threads);
    for group in envs.chunks_mut(per_thread) {
        Env::share_memo(group);
    }
    let mut rngs: Vec<Rng> = (0..threads)
        .map(|i| Rng::new(mix(s.seed ^ (i as u64 + 1))))
        .collect();
    let mut update_rng = Rng::new(mix(s.seed ^ 0xA5A5));
    let per_env = s.ppo.steps_per_update.div_ceil(envs_n).max(1);
    let began = Instant::now();
    let warm = match s.mask {
        Some(mask) if s.warm_start_epochs > 0 && resumed_steps == 0 => Some(warm_start(
            &mut net,
            &mut opt,
            starts,
            mask,
            s.warm_start_epochs,
            s.ppo.batch,
            &mut update_rng,
        )),
        _ => None,
    };
    let mut curve = Vec::new();
    let mut env_steps = resumed_steps;
    let mut builds = false;
    for u in 1u32.. {
        if env_steps >= s.max_steps {
            break;
        }
        let t0 = Instant::now();
        let rollout: Vec<Trajectory> = std::thread::scope(|scope| {
            let net = &net;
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
        let last = env_steps >= s.max_steps;
        if u % probe_every == 0 || last {
            // Deployment as the policy planner runs it; its sampled tries
            // only once the rollout's own samples built a shape (before,
            // they would fail the same way, at the price of an update).
            let tries = if completed > 0 || last {
                s.deploy_tries
            } else {
                0
            };
            built = probes
                .iter()
                .filter(|p| deploy_tries(&net, p, s.mask, tries, s.lookahead).is_ok())
                .count() as u32;
            builds = built as usize == probes.len();
        }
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
            deployed: [built, probes.len() as u32],
            timing: [
                (t1 - t0).as_secs_f64(),
                (t2 - t1).as_secs_f64(),
                (t3 - t2).as_secs_f64(),
            ],
        };
        curve.push(point);
        if !on_point(&point, &mut net) || (builds && s.stop_when_built) {
            break;
        }
    }
    Ok(Trained {
        net,
        curve,
        env_steps,
        builds,
        warm,
    })
}

/// Imitates the search planner's plans of `starts` (under `mask`) for
/// `epochs` epochs.
fn warm_start(
    net: &mut Policy,
    opt: &mut Adam,
    starts: &[BuildState],
    mask: Mask,
    epochs: usize,
    batch: usize,
    rng: &mut Rng,
) -> WarmStart {
    let t0 = Instant::now();
    let mut demos = Vec::new();
    let mut planned = 0;
    for (i, s) in starts.iter().enumerate() {
        let mut teacher = SearchPlanner::new(mask, i as u64);
        if let Ok(o) = teacher.plan(s.clone(), &mut NodeBudget(TEACHER_NODES)) {
            planned += 1;
            demos.extend(demonstrations(net, s, &o.steps, mask));
        }
    }
    let before = imitation_loss(net, &demos);
    // Imitation takes a larger step than PPO's fine-tuning.
    let mut imitation_opt = Adam::new(opt.lr * 10.0);
    for _ in 0..epochs {
        imitate_epoch(net, &mut imitation_opt, &demos, batch, 0.5, rng);
    }
    WarmStart {
        planned: [planned, starts.len()],
        demos: demos.len(),
        loss: [before, imitation_loss(net, &demos)],
        seconds: t0.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brickplan_shared::brick::{Inventory, Library};
    use brickplan_shared::grid::{Dims, Shape};

    /// The paper network under the full mask with the paper's PPO, for a
    /// 2×2×2 cube: 40 updates at most, stopping once it builds.
    fn cube_settings() -> TrainSettings {
        TrainSettings {
            network: NetworkKind::Paper,
            mask: Some(Mask::Full),
            max_steps: 256 * 40,
            seed: 1,
            ppo: PpoConfig::default(),
            stop_when_built: true,
            mode: MaskMode::Lazy,
            threads: 2,
            completion_bonus: 0.0,
            warm_start_epochs: 0,
            deploy_tries: DEPLOY_TRIES,
            lookahead: false,
        }
    }

    #[test]
    fn training_stops_once_deployment_builds_and_the_curve_counts_steps() {
        let lib = Library::standard();
        let d = Dims::new(2, 2, 2).unwrap();
        let cells: Vec<[u32; 3]> = (0..8).map(|i| d.cell(i)).collect();
        let start = BuildState::new(
            lib.clone(),
            Shape::new("cube", d, &cells).unwrap(),
            Inventory::paper(&lib),
            8,
        );
        let s = cube_settings();
        let mut heard = 0;
        let t = train(std::slice::from_ref(&start), &s, &mut |_| {
            heard += 1;
            true
        })
        .unwrap();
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
            std::slice::from_ref(&start),
            &TrainSettings {
                stop_when_built: false,
                ..s.clone()
            },
            &mut |_| false,
        )
        .unwrap();
        assert_eq!(t.curve.len(), 1);
        // Uncropped (the robot mask), the paper network is built for one
        // workspace.
        let wide = BuildState::new(
            lib.clone(),
            Shape::new("wide", Dims::new(3, 2, 2).unwrap(), &[[0, 0, 0]]).unwrap(),
            Inventory::paper(&lib),
            8,
        );
        let robot = TrainSettings {
            mask: Some(Mask::Robot),
            ..s.clone()
        };
        let e = train(&[start, wide], &robot, &mut |_| true).unwrap_err();
        assert!(matches!(e, TrainError::MixedSizes(..)), "{e}");
    }

    /// The cube of the test above in a corner of a 20×20×20 workspace: the
    /// paper network learns on its 2×2×2 box (the same size of network and
    /// the same training as the cube's own workspace), and its policy plans
    /// the cube where it stands in the big workspace.
    #[test]
    fn per_shape_training_crops_a_big_workspace_to_the_target() {
        use brickplan_shared::plan::deploy::PolicyPlanner;
        use brickplan_shared::plan::{NodeBudget, Planner};
        let lib = Library::standard();
        let big = Dims::new(20, 20, 20).unwrap();
        let cells: Vec<[u32; 3]> = (0..8)
            .map(|i| [11 + i % 2, 5 + (i / 2) % 2, i / 4])
            .collect();
        let start = BuildState::new(
            lib.clone(),
            Shape::new("cube", big, &cells).unwrap(),
            Inventory::paper(&lib),
            8,
        );
        let s = cube_settings();
        let t = train(std::slice::from_ref(&start), &s, &mut |_| true).unwrap();
        let Policy::Paper(net) = &t.net else {
            panic!("a paper network")
        };
        assert_eq!((net.dims.x, net.dims.y, net.dims.z), (2, 2, 2));
        assert_eq!(net.actions, Placement::action_count(&lib, net.dims));
        assert!(t.builds, "{:?}", t.curve.last());
        let mut planner = PolicyPlanner::new(t.net, Some(Mask::Full));
        let out = planner.plan(start.clone(), &mut NodeBudget(1)).unwrap();
        // Moved back: the bricks stand on the cube's own studs.
        for p in &out.steps {
            assert!((11..13).contains(&p.x) && (5..7).contains(&p.y), "{p:?}");
        }
        let report = brickplan_shared::mask::check_plan(
            start,
            &out.steps,
            Mask::Full,
            &brickplan_shared::stability::Analyzer::new(),
        );
        assert!(report.fault.is_none(), "{:?}", report.fault);
    }
}
