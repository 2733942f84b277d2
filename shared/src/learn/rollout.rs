//! The paper's MDP for learning: one environment that a policy steps, the
//! valid-action lists the mask gives, vanilla RL's terminal penalty, and
//! deployment: by maximum likelihood over the masked distribution, then by
//! sampling it.
//!
//! S (and U) are expensive: an LP per candidate. With [`MaskMode::Lazy`] the
//! cheap constraints (T, C, I, O and the path to the plate) mask the logits,
//! and S runs only on the action drawn: a rejected one is masked out (logit
//! −∞) and the draw repeats. Every action taken is valid under the full mask,
//! exactly as with the eager mask, and the greedy choice of deployment is the
//! same; only the normaliser of the log-probabilities may still count actions
//! that S would reject but that were never drawn. [`MaskMode::Exact`] runs S
//! on every candidate (the paper's mask, at an LP per candidate). S results
//! are memoised across episodes, which revisit the same partial builds, and
//! shared by the environments stepped together ([`Env::share_memo`]).

use std::sync::{Arc, Mutex};

use crate::env::BuildState;
use crate::mask::stability::StabilityCache;
use crate::mask::{self, Mask};
use crate::placement::Placement;
use crate::rng::Rng;
use crate::stability::Analyzer;

use super::network::Network;
use super::paper_net::{greedy, sample};
use super::ppo::{Step, Trajectory};

/// Reward of a step that breaks the mask without one (vanilla RL); the
/// episode ends with it.
pub const INVALID_PENALTY: f32 = -1.0;

/// How S (and U) enter the mask while learning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaskMode {
    /// S on every candidate before the policy chooses.
    Exact,
    /// S only on the action drawn (redrawn while S rejects it).
    Lazy,
}

/// The placements of `state` that pass `mask`'s cheap constraints (and, for
/// masks with S, the path to the plate).
pub fn cheap_candidates(state: &BuildState, mask: Mask) -> Vec<Placement> {
    mask::cheap_actions(state, mask.cheap_stage())
}

/// Every placement inside `state`'s workspace (vanilla RL's action space;
/// square kinds once, not once per orientation).
pub fn all_placements(state: &BuildState) -> Vec<Placement> {
    let dims = state.target.dims();
    let lib = &state.library;
    (0..Placement::action_count(lib, dims))
        .map(|a| Placement::from_action_index(a, dims))
        .filter(|p| !(p.ori == 1 && lib.kind(p.kind).is_square()))
        .filter(|p| p.footprint(lib).inside(dims))
        .collect()
}

/// The actions of `state` that pass `mask`'s cheap constraints (and, for
/// masks with S, the path to the plate) as flat indices, ascending.
pub fn cheap_valid(state: &BuildState, mask: Mask) -> Vec<u32> {
    flat_ascending(&cheap_candidates(state, mask), state)
}

/// The flat action indices of `cands` in `state`'s workspace, ascending.
fn flat_ascending(cands: &[Placement], state: &BuildState) -> Vec<u32> {
    let dims = state.target.dims();
    let mut v: Vec<u32> = cands.iter().map(|p| p.action_index(dims) as u32).collect();
    v.sort_unstable();
    v
}

/// Whether `p` passes S (and U) on `state`.
fn passes_expensive(
    state: &mut BuildState,
    mask: Mask,
    p: &Placement,
    cache: &mut StabilityCache,
    analyzer: &Analyzer,
) -> bool {
    mask::check_costly(state, p, mask, analyzer, Some(cache)).is_ok()
}

/// The valid actions of `state` under `mask` as flat indices, ascending; S
/// goes through `cache`.
pub fn valid_actions(
    state: &mut BuildState,
    mask: Mask,
    cache: &mut StabilityCache,
    analyzer: &Analyzer,
) -> Vec<u32> {
    let cands = valid_candidates(state, mask, cache, analyzer);
    flat_ascending(&cands, state)
}

/// The placements of `state` valid under `mask`; S goes through `cache`.
fn valid_candidates(
    state: &mut BuildState,
    mask: Mask,
    cache: &mut StabilityCache,
    analyzer: &Analyzer,
) -> Vec<Placement> {
    let mut cands = cheap_candidates(state, mask);
    if mask.runs_stability() {
        cands.retain(|p| passes_expensive(state, mask, p, cache, analyzer));
    }
    cands
}

/// One environment: the start states (an episode begins from one of them,
/// drawn at random), the current episode, and what the finished episodes
/// returned.
#[derive(Debug)]
pub struct Env {
    starts: Arc<[BuildState]>,
    state: BuildState,
    pick: Rng,
    /// The mask that filters the policy (`None`: vanilla RL, every action
    /// allowed and a rejected one ends the episode with a penalty).
    pub mask: Option<Mask>,
    /// How S enters the mask.
    pub mode: MaskMode,
    analyzer: Analyzer,
    /// S's memo, shared by the environments of one thread ([`Env::share_memo`]).
    memo: Arc<Mutex<StabilityCache>>,
    cands: Vec<Placement>,
    obs: Vec<f32>,
    valid: Vec<u32>,
    episode_return: f32,
    /// Returns of the episodes finished so far (drained by the caller).
    pub returns: Vec<f32>,
    /// Episodes that built the whole target.
    pub completed: u32,
    /// Extra reward for the step that completes the target (0 in the
    /// paper). The paper's reward is the share of voxels a step builds, so a
    /// dead end one brick short of the end costs little; a bonus makes
    /// finishing worth learning across many shapes.
    pub completion_bonus: f32,
    /// The dead-end lookahead (beyond the paper; [`deploy_tries`]): a drawn
    /// action after which the target can no longer be completed is masked
    /// out and the draw repeats, as S's lazy check does. A policy deployed
    /// with the lookahead learns in the MDP it is deployed in; trained
    /// without it, it learns to walk into the dead ends the lookahead then
    /// forbids, and fails a few voxels from the end.
    pub lookahead: bool,
}

impl Env {
    /// An environment that starts every episode from `start`, with S
    /// checked lazily.
    pub fn new(start: BuildState, mask: Option<Mask>) -> Self {
        Env::with_mode(start, mask, MaskMode::Lazy)
    }

    /// An environment with the mask's S checked as `mode` says.
    pub fn with_mode(start: BuildState, mask: Option<Mask>, mode: MaskMode) -> Self {
        Env::over(vec![start].into(), mask, mode, 0)
    }

    /// An environment whose episodes start from one of `starts` (not empty;
    /// shared by the environments of a trainer), drawn with a stream seeded
    /// by `seed`.
    pub fn over(starts: Arc<[BuildState]>, mask: Option<Mask>, mode: MaskMode, seed: u64) -> Self {
        let mut pick = Rng::new(seed);
        let state = starts[pick.below(starts.len())].clone();
        let mut e = Env {
            starts,
            state,
            pick,
            mask,
            mode,
            analyzer: Analyzer::new(),
            memo: Arc::default(),
            cands: Vec::new(),
            obs: Vec::new(),
            valid: Vec::new(),
            episode_return: 0.0,
            returns: Vec::new(),
            completed: 0,
            completion_bonus: 0.0,
            lookahead: false,
        };
        e.refresh();
        e
    }

    /// Makes every environment of `envs` use the first one's memo of S
    /// checks. Environments stepped together (one thread's batch) visit the
    /// same partial builds; one memo answers for all of them. The memo is
    /// exact, so sharing it changes no result, only the time.
    pub fn share_memo(envs: &mut [Env]) {
        if let Some((first, rest)) = envs.split_first_mut() {
            for e in rest {
                e.memo = first.memo.clone();
            }
        }
    }

    /// The candidates of the current state.
    fn refresh(&mut self) {
        self.cands = match (self.mask, self.mode) {
            (Some(m), MaskMode::Exact) => {
                let mut memo = lock(&self.memo);
                valid_candidates(&mut self.state, m, &mut memo, &self.analyzer)
            }
            (Some(m), MaskMode::Lazy) => cheap_candidates(&self.state, m),
            (None, _) => all_placements(&self.state),
        };
        self.valid.clear();
    }

    /// The observation and action ids of the current state for `net`.
    fn prepare<N: Network>(&mut self, net: &N) {
        net.observe(&self.state, &self.cands, &mut self.obs);
        self.valid = net.action_ids(&self.state, &self.cands);
    }

    fn reset(&mut self) {
        self.returns.push(self.episode_return);
        self.episode_return = 0.0;
        // A new cache per start shape would forget what S learnt; one cache
        // keyed by the placements serves them all.
        let i = self.pick.below(self.starts.len());
        self.state = self.starts[i].clone();
        self.refresh();
    }

    /// Draws an action from the masked distribution; lazily, S (and the
    /// lookahead) check the draw and a rejected action is masked out before
    /// drawing again.
    /// The candidate's position, the action id and its log-probability;
    /// `None` when nothing is left.
    fn draw(&mut self, logits: &[f32], rng: &mut Rng) -> Option<(usize, u32, f32)> {
        loop {
            if self.valid.is_empty() {
                return None;
            }
            let (a, logp) = sample(logits, &self.valid, rng.unit());
            let k = self.valid.iter().position(|&v| v == a)?;
            let Some(m) = self.mask else {
                return Some((k, a, logp));
            };
            let lazy = self.mode == MaskMode::Lazy && m.runs_stability();
            if !lazy && !self.lookahead {
                return Some((k, a, logp));
            }
            let p = self.cands[k];
            let passes = (!lazy || {
                let mut memo = lock(&self.memo);
                passes_expensive(&mut self.state, m, &p, &mut memo, &self.analyzer)
            }) && !(self.lookahead && dead_after(&mut self.state, m, p));
            if passes {
                return Some((k, a, logp));
            }
            self.valid.remove(k);
            self.cands.remove(k);
        }
    }

    /// Steps the policy `net` for `steps` steps (sampling from the masked
    /// distribution), resetting at each episode's end.
    pub fn collect<N: Network>(&mut self, net: &N, steps: usize, rng: &mut Rng) -> Trajectory {
        collect_batch(std::slice::from_mut(self), net, steps, rng)
            .pop()
            .unwrap_or_default()
    }

    /// Ends a dead-end episode (nothing valid is left) until the state has a
    /// valid action; false when even the starts have none.
    fn skip_dead_ends(&mut self, t: &mut Trajectory) -> bool {
        let mut resets = 0;
        while self.cands.is_empty() {
            if let Some(last) = t.steps.last_mut() {
                last.done = true;
            }
            self.reset();
            resets += 1;
            if resets > 4 * self.starts.len() + 4 {
                return false;
            }
        }
        true
    }

    /// Takes one step with the policy's `logits` and `value` for the current
    /// observation; pushes it onto `t`.
    fn act(&mut self, logits: &[f32], value: f32, rng: &mut Rng, t: &mut Trajectory) {
        let Some((k, action, logp)) = self.draw(logits, rng) else {
            // S rejected every candidate: a dead end, ended by the next
            // `skip_dead_ends`.
            self.cands.clear();
            return;
        };
        let p = self.cands[k];
        let (reward, done) = match self.mask {
            Some(_) => {
                let tr = self.state.apply(p);
                (tr.reward as f32, tr.done || tr.truncated)
            }
            None => {
                // Vanilla RL: the environment, not the policy, applies the
                // full mask.
                match mask::check(&mut self.state, &p, Mask::Full, &self.analyzer) {
                    Ok(_) => {
                        let tr = self.state.apply(p);
                        (tr.reward as f32, tr.done || tr.truncated)
                    }
                    Err(_) => (INVALID_PENALTY, true),
                }
            }
        };
        let mut reward = reward;
        if self.state.done() {
            self.completed += 1;
            reward += self.completion_bonus;
        }
        self.episode_return += reward;
        t.steps.push(Step {
            obs: std::mem::take(&mut self.obs),
            valid: std::mem::take(&mut self.valid),
            action,
            logp,
            value,
            reward,
            done,
        });
        if done {
            self.reset();
        } else {
            self.refresh();
        }
    }
}

/// Steps every environment of `envs` for `steps` steps in lockstep, with one
/// batched forward pass of `net` per step (a batch of 8 costs a fifth per
/// sample of eight single passes); one trajectory per environment.
pub fn collect_batch<N: Network>(
    envs: &mut [Env],
    net: &N,
    steps: usize,
    rng: &mut Rng,
) -> Vec<Trajectory> {
    let mut out: Vec<Trajectory> = envs.iter().map(|_| Trajectory::default()).collect();
    let mut stuck = vec![false; envs.len()];
    loop {
        let mut active = Vec::new();
        for (i, e) in envs.iter_mut().enumerate() {
            if out[i].steps.len() < steps && !stuck[i] {
                if e.skip_dead_ends(&mut out[i]) {
                    e.prepare(net);
                    active.push(i);
                } else {
                    stuck[i] = true;
                }
            }
        }
        if active.is_empty() {
            break;
        }
        let f = {
            let obs: Vec<&[f32]> = active.iter().map(|&i| &envs[i].obs[..]).collect();
            net.forward(&obs)
        };
        for (j, &i) in active.iter().enumerate() {
            envs[i].act(f.logits_of(j), f.values[j], rng, &mut out[i]);
        }
    }
    // The value after each trajectory's last step, where the episode goes on.
    let open: Vec<usize> = (0..envs.len())
        .filter(|&i| out[i].steps.last().is_some_and(|s| !s.done) && !envs[i].cands.is_empty())
        .collect();
    if !open.is_empty() {
        for &i in &open {
            envs[i].prepare(net);
        }
        let obs: Vec<&[f32]> = open.iter().map(|&i| &envs[i].obs[..]).collect();
        let f = net.forward(&obs);
        for (j, &i) in open.iter().enumerate() {
            out[i].bootstrap = f.values[j];
        }
    }
    out
}

/// The memo, also after a thread panicked holding it (its entries are
/// whole: each is inserted in one call).
fn lock(memo: &Mutex<StabilityCache>) -> std::sync::MutexGuard<'_, StabilityCache> {
    memo.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Where deployment stopped: why, and the steps taken up to there.
#[derive(Debug, Clone, PartialEq)]
pub struct Stuck {
    /// The reason, with how much was built.
    pub why: String,
    /// The steps taken.
    pub partial: Vec<Placement>,
}

impl std::fmt::Display for Stuck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.why)
    }
}

/// Sampled rollouts deployment tries after the most likely one fails
/// ([`deploy_tries`]; the policy planner's default).
pub const DEPLOY_TRIES: u32 = 16;

/// Deployment by maximum likelihood: from `start`, the most likely action the
/// mask allows, until the target is built. The placements, or why not.
///
/// Without a mask (vanilla RL's policy) the most likely of every placement
/// is taken, and deployment fails at the first one the full mask rejects.
pub fn deploy<N: Network>(
    net: &N,
    start: &BuildState,
    mask: Option<Mask>,
) -> Result<Vec<Placement>, Stuck> {
    deploy_tries(net, start, mask, 0, false)
}

/// Deployment of the stochastic policy PPO trained: the most likely rollout
/// first ([`deploy`]); while it fails, up to `tries` rollouts that draw each
/// action from the masked distribution (try `t` draws from a generator
/// seeded by `t` alone, so training's check that deployment builds the
/// shape and every later deployment of the policy agree). The first rollout
/// that builds the target, or the most likely one's failure. S results are
/// shared by the tries.
///
/// With `lookahead` (the dead-end lookahead, beyond the paper, whose mask
/// judges a step alone), a rollout also passes by an action after which the
/// target can no longer be completed: a voxel no step can fill
/// ([`mask::unfillable_voxel`]) or a region whose last brick could not be
/// pressed ([`mask::sealed_region`]). Both rules are sound (they never pass
/// by an action from which the target could still be built), so the
/// lookahead is an action mask in the paper's sense; a policy deployed with
/// it should be trained with it ([`Env::lookahead`]).
pub fn deploy_tries<N: Network>(
    net: &N,
    start: &BuildState,
    mask: Option<Mask>,
    tries: u32,
    lookahead: bool,
) -> Result<Vec<Placement>, Stuck> {
    let analyzer = Analyzer::new();
    let mut cache = StabilityCache::new();
    let first = follow(net, start, mask, None, lookahead, &mut cache, &analyzer);
    let Err(mut stuck) = first else {
        return first;
    };
    for t in 0..tries {
        let mut rng = Rng::new(crate::rng::mix(u64::from(t) + 1));
        if let Ok(plan) = follow(
            net,
            start,
            mask,
            Some(&mut rng),
            lookahead,
            &mut cache,
            &analyzer,
        ) {
            return Ok(plan);
        }
    }
    if tries > 0 {
        stuck.why = format!(
            "{}; none of {tries} rollouts sampled from the policy built it either",
            stuck.why
        );
    }
    Err(stuck)
}

/// Whether placing `p` leads to a dead end the lookahead sees: a voxel that
/// no step under `mask` can fill, or a sealed region
/// ([`mask::cheap_actions_or_dead_end`]).
fn dead_after(state: &mut BuildState, mask: Mask, p: Placement) -> bool {
    state.apply(p);
    let dead = mask::cheap_actions_or_dead_end(state, mask).is_err();
    state.undo();
    dead
}

/// One rollout of `net` from `start`: each step the most likely action the
/// mask allows (`rng` `None`), or one drawn from the masked distribution;
/// with `lookahead`, none that leads to a dead end ([`deploy_tries`]).
fn follow<N: Network>(
    net: &N,
    start: &BuildState,
    mask: Option<Mask>,
    mut rng: Option<&mut Rng>,
    lookahead: bool,
    cache: &mut StabilityCache,
    analyzer: &Analyzer,
) -> Result<Vec<Placement>, Stuck> {
    let mut state = start.clone();
    let mut obs = Vec::new();
    while !state.done() {
        let stuck = |state: &BuildState, why: String| Stuck {
            why,
            partial: state.assembly.placements(),
        };
        if state.steps() >= state.max_steps {
            let why = format!(
                "the policy used all {} steps without finishing ({} of {} voxels)",
                state.max_steps,
                state.built.len(),
                state.target.voxels.len()
            );
            return Err(stuck(&state, why));
        }
        // The chosen action that passes every constraint: the cheap ones
        // mask the logits, S (and U) check the choice until one passes.
        // A voxel no step can fill ends the rollout at once: it cannot
        // build the target from here.
        let mut cands = match mask {
            Some(m) => match mask::cheap_actions_or_dead_end(&state, m.cheap_stage()) {
                Ok(cands) => cands,
                Err(c) => {
                    let why = format!(
                        "a dead end after {} steps ({} of {} voxels built): voxel {c:?} can no longer be filled",
                        state.steps(),
                        state.built.len(),
                        state.target.voxels.len()
                    );
                    return Err(stuck(&state, why));
                }
            },
            None => all_placements(&state),
        };
        net.observe(&state, &cands, &mut obs);
        let mut valid = net.action_ids(&state, &cands);
        let f = net.forward(&[&obs]);
        let logits = f.logits_of(0);
        let choice = loop {
            if valid.is_empty() {
                break None;
            }
            let a = match rng.as_deref_mut() {
                None => greedy(logits, &valid),
                Some(r) => Some(sample(logits, &valid, r.unit()).0),
            };
            let Some(a) = a else {
                break None;
            };
            let Some(k) = valid.iter().position(|&v| v == a) else {
                break None;
            };
            let p = cands[k];
            match mask {
                Some(m)
                    if !passes_expensive(&mut state, m, &p, cache, analyzer)
                        || lookahead && dead_after(&mut state, m, p) =>
                {
                    valid.remove(k);
                    cands.remove(k);
                }
                Some(_) => break Some(p),
                None => match mask::check(&mut state, &p, Mask::Full, analyzer) {
                    Ok(_) => break Some(p),
                    Err(r) => {
                        let why = format!(
                            "step {}: the policy's choice breaks {}",
                            state.steps() + 1,
                            r
                        );
                        return Err(stuck(&state, why));
                    }
                },
            }
        };
        let Some(p) = choice else {
            let why = format!(
                "no valid action after {} steps ({} of {} voxels built)",
                state.steps(),
                state.built.len(),
                state.target.voxels.len()
            );
            return Err(stuck(&state, why));
        };
        state.apply(p);
    }
    Ok(state.assembly.placements())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::{Inventory, Library};
    use crate::grid::{Dims, Shape};
    use crate::learn::nn::Adam;
    use crate::learn::paper_net::{observe, PaperNet};
    use crate::learn::ppo::{update, PpoConfig};

    #[test]
    fn a_shared_memo_changes_no_step_and_runs_fewer_analyses() {
        let start = selfsup_045();
        let lib = start.library.clone();
        let dims = start.target.dims();
        let net = PaperNet::new(dims, Placement::action_count(&lib, dims), 3);
        let run = |share: bool| {
            let mut envs: Vec<Env> = (0..4)
                .map(|_| Env::new(start.clone(), Some(Mask::Full)))
                .collect();
            if share {
                Env::share_memo(&mut envs);
            }
            let t = collect_batch(&mut envs, &net, 40, &mut Rng::new(9));
            let steps: Vec<Vec<(u32, f32, bool)>> = t
                .iter()
                .map(|t| {
                    t.steps
                        .iter()
                        .map(|s| (s.action, s.reward, s.done))
                        .collect()
                })
                .collect();
            let analyses: u64 = if share {
                lock(&envs[0].memo).misses
            } else {
                envs.iter().map(|e| lock(&e.memo).misses).sum()
            };
            (steps, analyses)
        };
        let (alone, alone_runs) = run(false);
        let (shared, shared_runs) = run(true);
        assert_eq!(alone, shared);
        assert!(
            shared_runs < alone_runs,
            "shared {shared_runs} vs separate {alone_runs} analyses"
        );
    }

    /// The start of the 10-step generated shape the learning benches use.
    fn selfsup_045() -> BuildState {
        let lib = Library::standard();
        let text = include_str!("../../../assets/benchmarks/selfsup/selfsup_045.shape.json");
        let shape =
            crate::format::shape::read_shape(&crate::format::parse(text).unwrap(), &lib).unwrap();
        BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 60)
    }

    fn pillar() -> BuildState {
        let lib = Library::standard();
        let d = Dims::new(2, 2, 2).unwrap();
        let cells: Vec<[u32; 3]> = (0..8).map(|i| d.cell(i)).collect();
        BuildState::new(
            lib.clone(),
            Shape::new("cube", d, &cells).unwrap(),
            Inventory::paper(&lib),
            8,
        )
    }

    #[test]
    fn masked_rollouts_take_only_valid_actions() {
        let start = pillar();
        let net = PaperNet::new(
            start.target.dims(),
            Placement::action_count(&start.library, start.target.dims()),
            1,
        );
        let mut env = Env::new(start.clone(), Some(Mask::Full));
        let t = env.collect(&net, 40, &mut Rng::new(2));
        assert_eq!(t.steps.len(), 40);
        assert!(t.steps.iter().all(|s| s.valid.contains(&s.action)));
        assert!(
            t.steps.iter().all(|s| s.reward > 0.0),
            "every masked step builds"
        );
        // Episodes ended and restarted; some built the cube, others reached
        // a dead end (a voxel shut in between a brick and the plate).
        assert!(env.completed > 0, "{} episodes", env.returns.len());
        assert!(env.returns.len() >= env.completed as usize);
        assert!(env.returns.iter().all(|&r| r > 0.0 && r <= 1.0 + 1e-6));
        // Vanilla RL: any action; a bad one ends the episode with the penalty.
        let mut vanilla = Env::new(start, None);
        let t = vanilla.collect(&net, 40, &mut Rng::new(3));
        assert!(t
            .steps
            .iter()
            .any(|s| s.reward == INVALID_PENALTY && s.done));
    }

    /// Greedy deployment with S checked on the best candidates only makes
    /// the same choices as greedy over the eagerly computed full mask.
    #[test]
    fn lazy_s_deploys_exactly_like_the_eager_mask() {
        let start = selfsup_045();
        let lib = start.library.clone();
        let dims = start.target.dims();
        let actions = Placement::action_count(&lib, dims);
        let analyzer = Analyzer::new();
        let mut rejected_somewhere = false;
        for seed in 0..3 {
            let net = PaperNet::new(dims, actions, seed);
            let lazy = deploy(&net, &start, Some(Mask::Full));
            // The eager version of the same loop.
            let mut state = start.clone();
            let mut cache = StabilityCache::new();
            let mut obs = Vec::new();
            let mut eager = Vec::new();
            while !state.done() && state.steps() < state.max_steps {
                let valid = valid_actions(&mut state, Mask::Full, &mut cache, &analyzer);
                rejected_somewhere |= valid.len() < cheap_valid(&state, Mask::Full).len();
                observe(&state, &mut obs);
                let Some(a) = greedy(&net.forward(&obs, 1).0, &valid) else {
                    break;
                };
                let p = Placement::from_action_index(a as usize, dims);
                let p = Placement::new(&lib, p.kind, p.x, p.y, p.z, p.ori);
                eager.push(p);
                state.apply(p);
            }
            match lazy {
                Ok(steps) => assert_eq!(steps, eager, "seed {seed}"),
                Err(_) => assert!(!state.done(), "seed {seed}: eager built it"),
            }
        }
        assert!(rejected_somewhere, "S turned some cheap candidate down");
    }

    /// The cube has dead ends (a 1×2 laid over an empty cell shuts it in):
    /// an untrained policy's most likely actions reach one, and PPO learns
    /// to avoid them until deployment builds the cube.
    #[test]
    fn ppo_learns_to_build_the_cube_without_dead_ends() {
        let start = pillar();
        let dims = start.target.dims();
        let actions = Placement::action_count(&start.library, dims);
        // A start whose most likely actions lead into a dead end.
        let mut net = (0..100)
            .map(|seed| PaperNet::new(dims, actions, seed))
            .find(|n| deploy(n, &start, Some(Mask::Full)).is_err())
            .expect("some initialisation gets stuck");
        let cfg = PpoConfig::default();
        let mut opt = Adam::new(cfg.lr);
        let mut envs = [
            Env::new(start.clone(), Some(Mask::Full)),
            Env::new(start.clone(), Some(Mask::Full)),
        ];
        let mut rng = Rng::new(5);
        let mut updates = 0;
        while deploy(&net, &start, Some(Mask::Full)).is_err() {
            updates += 1;
            assert!(updates <= 60, "not learnt in 60 updates");
            let rollout: Vec<Trajectory> = envs
                .iter_mut()
                .map(|e| e.collect(&net, cfg.steps_per_update / 2, &mut rng))
                .collect();
            update(&mut net, &mut opt, &cfg, &rollout, &mut rng);
        }
        let plan = deploy(&net, &start, Some(Mask::Full)).unwrap();
        let report = mask::check_plan(start, &plan, Mask::Full, &Analyzer::new());
        assert!(report.fault.is_none(), "{:?}", report.fault);
        eprintln!("built after {updates} updates");
    }

    /// The cube, and up to five untrained paper networks whose most likely
    /// rollout under the full mask gets stuck there.
    fn stuck_on_the_cube() -> (BuildState, Vec<PaperNet>) {
        let start = pillar();
        let dims = start.target.dims();
        let actions = Placement::action_count(&start.library, dims);
        let stuck: Vec<PaperNet> = (0..100)
            .map(|seed| PaperNet::new(dims, actions, seed))
            .filter(|n| deploy(n, &start, Some(Mask::Full)).is_err())
            .take(5)
            .collect();
        assert!(!stuck.is_empty(), "some initialisation gets stuck");
        (start, stuck)
    }

    /// An untrained policy whose most likely rollout shuts a cell of the
    /// cube in (the rollout ends there, at once): sampled tries find a way
    /// round (every step valid), the same way each time, and with no tries
    /// deployment is the most likely rollout's failure.
    #[test]
    fn sampled_tries_build_what_the_most_likely_rollout_does_not() {
        let (start, stuck) = stuck_on_the_cube();
        let mut rescued = 0;
        for net in &stuck {
            let greedy = deploy(net, &start, Some(Mask::Full)).unwrap_err();
            // The rollout ended where it shut a cell in, and says which.
            let mut at = start.clone();
            for p in &greedy.partial {
                at.apply(*p);
            }
            let shut = mask::cheap_actions_or_dead_end(&at, Mask::Heuristic).unwrap_err();
            assert!(
                greedy.why.starts_with("a dead end after")
                    && greedy
                        .why
                        .contains(&format!("voxel {shut:?} can no longer be filled")),
                "{}",
                greedy.why
            );
            let none = deploy_tries(net, &start, Some(Mask::Full), 0, false).unwrap_err();
            assert_eq!(none.why, greedy.why);
            assert_eq!(none.partial, greedy.partial);
            match deploy_tries(net, &start, Some(Mask::Full), DEPLOY_TRIES, false) {
                Ok(plan) => {
                    rescued += 1;
                    let report =
                        mask::check_plan(start.clone(), &plan, Mask::Full, &Analyzer::new());
                    assert!(report.fault.is_none(), "{:?}", report.fault);
                    let again = deploy_tries(net, &start, Some(Mask::Full), DEPLOY_TRIES, false);
                    assert_eq!(again.ok(), Some(plan), "repeatable");
                }
                Err(e) => {
                    assert!(e.why.contains("none of 16 rollouts"), "{}", e.why);
                    assert_eq!(e.partial, greedy.partial);
                }
            }
        }
        assert!(rescued > 0, "no sampled try built the cube");
    }

    /// Training with the lookahead: an untrained policy on a stool (two
    /// legs two layers high under a four-stud seat) never takes the seat
    /// before both legs stand, which seals the second leg in; without it,
    /// some of its episodes do and end short of the target.
    #[test]
    fn training_with_the_lookahead_never_walks_into_a_sealed_leg() {
        let start = mask::stool();
        let (lib, d) = (&start.library, start.target.dims());
        let net = PaperNet::new(d, Placement::action_count(lib, d), 5);
        let episodes = |lookahead: bool| {
            let mut e = Env::new(start.clone(), Some(Mask::Full));
            e.lookahead = lookahead;
            e.collect(&net, 600, &mut Rng::new(3));
            (e.returns.len(), e.completed)
        };
        let (with, completed) = episodes(true);
        assert!(with > 20, "{with} episodes");
        assert_eq!(completed as usize, with, "every episode builds the stool");
        let (without, completed) = episodes(false);
        assert!(
            (completed as usize) < without,
            "{completed} of {without} episodes built it without the lookahead"
        );
    }

    /// With the lookahead, deployment never shuts a cell in: untrained
    /// policies whose most likely rollout does build the cube once that
    /// action is passed by, or stop where nothing is left.
    #[test]
    fn the_lookahead_passes_by_actions_that_shut_a_cell_in() {
        let (start, stuck) = stuck_on_the_cube();
        let mut built = 0;
        for net in &stuck {
            match deploy_tries(net, &start, Some(Mask::Full), 0, true) {
                Ok(plan) => {
                    built += 1;
                    let report =
                        mask::check_plan(start.clone(), &plan, Mask::Full, &Analyzer::new());
                    assert!(report.fault.is_none(), "{:?}", report.fault);
                }
                Err(e) => assert!(!e.why.starts_with("a dead end"), "{}", e.why),
            }
        }
        assert!(built > 0, "the lookahead rescued none of {}", stuck.len());
    }
}
