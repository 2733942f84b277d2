//! What PPO, the rollouts and deployment ask of a policy network, and the two
//! networks that offer it.
//!
//! A state's candidate actions are placements (those the mask's cheap
//! constraints allow, or every placement of the workspace for vanilla RL).
//! A network observes the state and its candidates, names each candidate by
//! an action id, and maps a batch of observations to one logit per action
//! id of each sample and a value:
//!
//! - [`PaperNet`] (the paper's): the observation is the built and target
//!   voxels; the logits cover every flat action of the workspace, and a
//!   candidate's id is its flat index. One network per workspace.
//! - [`GeneralistNet`] (beyond the paper): the observation is each
//!   candidate's [`features`]; a shared MLP scores each candidate, and the
//!   value reads the mean of the candidates' hidden activations. A
//!   candidate's id is its position, so one network serves any workspace.
//!
//! [`Policy`] is either, as read from a policy file.

use crate::env::BuildState;
use crate::placement::Placement;
use crate::rng::Rng;

use super::features::{features, FEATURES};
use super::nn::{tanh, tanh_backward, Dense, Param};
use super::paper_net::{observe, Activations, PaperNet};

/// A forward pass over a batch: sample `j`'s logits are
/// `logits[offsets[j]..offsets[j + 1]]`, indexed by action id.
#[derive(Debug, Clone)]
pub struct Forward<A> {
    /// Every sample's logits, one after another.
    pub logits: Vec<f32>,
    /// Where each sample's logits begin, and one past the last.
    pub offsets: Vec<usize>,
    /// One value per sample.
    pub values: Vec<f32>,
    /// What the backward pass needs.
    pub acts: A,
}

impl<A> Forward<A> {
    /// Sample `j`'s logits.
    pub fn logits_of(&self, j: usize) -> &[f32] {
        &self.logits[self.offsets[j]..self.offsets[j + 1]]
    }
}

/// A policy-and-value network as PPO and the rollouts use it.
pub trait Network {
    /// Activations kept for the backward pass.
    type Acts;
    /// The observation of `state` whose candidate actions are `cands`.
    fn observe(&self, state: &BuildState, cands: &[Placement], out: &mut Vec<f32>);
    /// The action id of candidate `i`, placement `p`, of `state`.
    fn action_id(&self, state: &BuildState, i: usize, p: &Placement) -> u32;
    /// The action ids of every candidate of `state`, in order.
    fn action_ids(&self, state: &BuildState, cands: &[Placement]) -> Vec<u32> {
        cands
            .iter()
            .enumerate()
            .map(|(i, p)| self.action_id(state, i, p))
            .collect()
    }
    /// Logits and values of a batch of observations.
    fn forward(&self, obs: &[&[f32]]) -> Forward<Self::Acts>;
    /// Accumulates the parameters' gradients for loss gradients laid out as
    /// the forward pass's logits and values.
    fn backward(&mut self, acts: &Self::Acts, dlogits: &[f32], dvalues: &[f32]);
    /// Every parameter, in the policy file's order.
    fn params(&mut self) -> Vec<&mut Param>;
}

impl Network for PaperNet {
    type Acts = Activations;

    fn observe(&self, state: &BuildState, _cands: &[Placement], out: &mut Vec<f32>) {
        observe(state, out);
    }

    fn action_id(&self, state: &BuildState, _i: usize, p: &Placement) -> u32 {
        p.action_index(state.target.dims()) as u32
    }

    fn forward(&self, obs: &[&[f32]]) -> Forward<Activations> {
        let x: Vec<f32> = obs.concat();
        let (logits, values, acts) = PaperNet::forward(self, &x, obs.len());
        Forward {
            logits,
            offsets: (0..=obs.len()).map(|j| j * self.actions).collect(),
            values,
            acts,
        }
    }

    fn backward(&mut self, acts: &Activations, dlogits: &[f32], dvalues: &[f32]) {
        PaperNet::backward(self, acts, dlogits, dvalues);
    }

    fn params(&mut self) -> Vec<&mut Param> {
        PaperNet::params(self)
    }
}

/// Hidden widths of the generalist's candidate MLP.
pub const GENERALIST_HIDDEN: [usize; 2] = [64, 64];

/// The generalist network: a candidate MLP (features → 64 → 64, tanh) with a
/// score head, and a value head on the candidates' mean activation.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneralistNet {
    /// Features → first hidden layer.
    pub fc1: Dense,
    /// First → second hidden layer.
    pub fc2: Dense,
    /// Second hidden layer → the candidate's logit.
    pub pi: Dense,
    /// Mean second hidden layer → the state's value.
    pub v: Dense,
}

/// What the generalist's forward pass keeps.
#[derive(Debug, Clone, Default)]
pub struct GeneralistActs {
    x: Vec<f32>,
    h1: Vec<f32>,
    h2: Vec<f32>,
    pooled: Vec<f32>,
    offsets: Vec<usize>,
}

impl GeneralistNet {
    /// A freshly initialised network.
    pub fn new(seed: u64) -> Self {
        let mut rng = Rng::new(seed);
        let [h1, h2] = GENERALIST_HIDDEN;
        GeneralistNet {
            fc1: Dense::new(FEATURES, h1, 1.0, &mut rng),
            fc2: Dense::new(h1, h2, 1.0, &mut rng),
            pi: Dense::new(h2, 1, 0.01, &mut rng),
            v: Dense::new(h2, 1, 1.0, &mut rng),
        }
    }
}

impl Network for GeneralistNet {
    type Acts = GeneralistActs;

    fn observe(&self, state: &BuildState, cands: &[Placement], out: &mut Vec<f32>) {
        features(state, cands, out);
    }

    fn action_id(&self, _state: &BuildState, i: usize, _p: &Placement) -> u32 {
        i as u32
    }

    fn forward(&self, obs: &[&[f32]]) -> Forward<GeneralistActs> {
        let mut offsets = Vec::with_capacity(obs.len() + 1);
        offsets.push(0);
        for o in obs {
            offsets.push(offsets[offsets.len() - 1] + o.len() / FEATURES);
        }
        let rows = offsets[obs.len()];
        let x: Vec<f32> = obs.concat();
        let mut h1 = self.fc1.forward(&x, rows);
        tanh(&mut h1);
        let mut h2 = self.fc2.forward(&h1, rows);
        tanh(&mut h2);
        let logits = self.pi.forward(&h2, rows);
        let w = GENERALIST_HIDDEN[1];
        let mut pooled = vec![0.0f32; obs.len() * w];
        for j in 0..obs.len() {
            let (a, b) = (offsets[j], offsets[j + 1]);
            let n = (b - a).max(1) as f32;
            let dst = &mut pooled[j * w..(j + 1) * w];
            for r in a..b {
                for (d, h) in dst.iter_mut().zip(&h2[r * w..(r + 1) * w]) {
                    *d += h / n;
                }
            }
        }
        let values = self.v.forward(&pooled, obs.len());
        Forward {
            logits,
            offsets: offsets.clone(),
            values,
            acts: GeneralistActs {
                x,
                h1,
                h2,
                pooled,
                offsets,
            },
        }
    }

    fn backward(&mut self, a: &GeneralistActs, dlogits: &[f32], dvalues: &[f32]) {
        let rows = a.offsets[a.offsets.len() - 1];
        let batch = a.offsets.len() - 1;
        let w = GENERALIST_HIDDEN[1];
        let mut d2 = self.pi.backward(&a.h2, dlogits, rows, true);
        let dpooled = self.v.backward(&a.pooled, dvalues, batch, true);
        for j in 0..batch {
            let (s, e) = (a.offsets[j], a.offsets[j + 1]);
            let n = (e - s).max(1) as f32;
            let src = &dpooled[j * w..(j + 1) * w];
            for r in s..e {
                for (d, g) in d2[r * w..(r + 1) * w].iter_mut().zip(src) {
                    *d += g / n;
                }
            }
        }
        tanh_backward(&a.h2, &mut d2);
        let mut d1 = self.fc2.backward(&a.h1, &d2, rows, true);
        tanh_backward(&a.h1, &mut d1);
        self.fc1.backward(&a.x, &d1, rows, false);
    }

    fn params(&mut self) -> Vec<&mut Param> {
        vec![
            &mut self.fc1.w,
            &mut self.fc1.b,
            &mut self.fc2.w,
            &mut self.fc2.b,
            &mut self.pi.w,
            &mut self.pi.b,
            &mut self.v.w,
            &mut self.v.b,
        ]
    }
}

/// Either network, as a policy file holds it.
// One value per training or policy file, never stored in bulk: the variants'
// sizes do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Policy {
    /// The paper's network, for one workspace.
    Paper(PaperNet),
    /// The generalist, for any workspace.
    Generalist(GeneralistNet),
}

/// The activations of either network.
#[derive(Debug, Clone)]
pub enum PolicyActs {
    /// Of the paper network.
    Paper(Activations),
    /// Of the generalist.
    Generalist(GeneralistActs),
}

impl Policy {
    /// Which network it is.
    pub fn kind(&self) -> NetworkKind {
        match self {
            Policy::Paper(_) => NetworkKind::Paper,
            Policy::Generalist(_) => NetworkKind::Generalist,
        }
    }

    /// The network's name in policy files and on the command line.
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }
}

/// The paper's entropy coefficient (PPO's default, [`super::ppo::PpoConfig`]).
pub const PAPER_ENTROPY: f32 = 0.1;

/// Which network: the paper's or the generalist.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NetworkKind {
    /// The paper's, for one workspace.
    Paper,
    /// The generalist, for any shape.
    Generalist,
}

impl NetworkKind {
    /// Every network.
    pub const ALL: [NetworkKind; 2] = [NetworkKind::Paper, NetworkKind::Generalist];
    /// Their names (policy files, `--network`, the API, the page), in the
    /// same order.
    pub const NAMES: [&'static str; 2] = ["paper", "generalist"];

    /// Its name (`paper`, `generalist`).
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// By name (`paper`, `generalist`).
    pub fn parse(name: &str) -> Option<NetworkKind> {
        Self::ALL.into_iter().find(|n| n.name() == name)
    }

    /// The entropy coefficient it trains with unless told otherwise: the
    /// paper's 0.1 for the paper network; 0.01 for the generalist, whose
    /// candidates are scored by shared weights (0.1 kept its greedy choice
    /// from improving in our runs).
    pub fn default_entropy(self) -> f32 {
        match self {
            NetworkKind::Paper => PAPER_ENTROPY,
            NetworkKind::Generalist => 0.01,
        }
    }

    /// The completion bonus it trains with unless told otherwise: none for
    /// the paper network (the paper's reward), 1 for the generalist.
    pub fn default_completion_bonus(self) -> f32 {
        match self {
            NetworkKind::Paper => 0.0,
            NetworkKind::Generalist => 1.0,
        }
    }
}

impl Network for Policy {
    type Acts = PolicyActs;

    fn observe(&self, state: &BuildState, cands: &[Placement], out: &mut Vec<f32>) {
        match self {
            Policy::Paper(n) => Network::observe(n, state, cands, out),
            Policy::Generalist(n) => n.observe(state, cands, out),
        }
    }

    fn action_id(&self, state: &BuildState, i: usize, p: &Placement) -> u32 {
        match self {
            Policy::Paper(n) => n.action_id(state, i, p),
            Policy::Generalist(n) => n.action_id(state, i, p),
        }
    }

    fn forward(&self, obs: &[&[f32]]) -> Forward<PolicyActs> {
        fn wrap<A>(f: Forward<A>, g: fn(A) -> PolicyActs) -> Forward<PolicyActs> {
            Forward {
                logits: f.logits,
                offsets: f.offsets,
                values: f.values,
                acts: g(f.acts),
            }
        }
        match self {
            Policy::Paper(n) => wrap(Network::forward(n, obs), PolicyActs::Paper),
            Policy::Generalist(n) => wrap(n.forward(obs), PolicyActs::Generalist),
        }
    }

    fn backward(&mut self, acts: &PolicyActs, dlogits: &[f32], dvalues: &[f32]) {
        match (self, acts) {
            (Policy::Paper(n), PolicyActs::Paper(a)) => Network::backward(n, a, dlogits, dvalues),
            (Policy::Generalist(n), PolicyActs::Generalist(a)) => n.backward(a, dlogits, dvalues),
            // A forward pass of one network never reaches the other's backward.
            _ => {}
        }
    }

    fn params(&mut self) -> Vec<&mut Param> {
        match self {
            Policy::Paper(n) => Network::params(n),
            Policy::Generalist(n) => n.params(),
        }
    }
}

/// Test support: checks the gradients a backward pass accumulated in
/// `net`'s parameters against central differences of `loss`, at about
/// `samples` evenly spaced values of each tensor, within
/// `tol`·(1 + |numeric|).
#[cfg(test)]
pub(crate) fn assert_gradients<N: Network>(
    net: &mut N,
    loss: impl Fn(&N) -> f32,
    samples: usize,
    tol: f32,
) {
    let grads: Vec<Vec<f32>> = net.params().iter().map(|p| p.g.clone()).collect();
    for (pi, g) in grads.iter().enumerate() {
        for i in (0..g.len()).step_by((g.len() / samples).max(1)) {
            let w0 = net.params()[pi].w[i];
            let h = 1e-2;
            net.params()[pi].w[i] = w0 + h;
            let up = loss(net);
            net.params()[pi].w[i] = w0 - h;
            let down = loss(net);
            net.params()[pi].w[i] = w0;
            let numeric = (up - down) / (2.0 * h);
            assert!(
                (g[i] - numeric).abs() <= tol * (1.0 + numeric.abs()),
                "param {pi}[{i}]: {} vs {numeric}",
                g[i]
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn network_names_round_trip() {
        for (k, name) in NetworkKind::ALL.into_iter().zip(NetworkKind::NAMES) {
            assert_eq!(k.name(), name);
            assert_eq!(NetworkKind::parse(name), Some(k));
        }
        assert_eq!(NetworkKind::parse("Paper"), None);
    }

    #[test]
    fn the_generalist_backward_pass_matches_finite_differences() {
        let mut net = GeneralistNet::new(3);
        net.pi = Dense::new(GENERALIST_HIDDEN[1], 1, 1.0, &mut Rng::new(4));
        // Two samples with 3 and 2 candidates.
        let o1: Vec<f32> = (0..3 * FEATURES).map(|i| (i as f32 * 0.37).sin()).collect();
        let o2: Vec<f32> = (0..2 * FEATURES).map(|i| (i as f32 * 0.71).cos()).collect();
        let obs: [&[f32]; 2] = [&o1, &o2];
        let cl = [0.3f32, -0.8, 1.1, 0.5, -0.2];
        let cv = [0.9f32, -1.4];
        let loss = |n: &GeneralistNet| {
            let f = n.forward(&obs);
            assert_eq!(f.offsets, vec![0, 3, 5]);
            f.logits.iter().zip(&cl).map(|(a, b)| a * b).sum::<f32>()
                + f.values.iter().zip(&cv).map(|(a, b)| a * b).sum::<f32>()
        };
        let f = net.forward(&obs);
        net.backward(&f.acts, &cl, &cv);
        assert_gradients(&mut net, loss, 5, 2e-2);
    }
}
