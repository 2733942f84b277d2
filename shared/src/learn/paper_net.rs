//! The paper's policy network and its masked action distribution.
//!
//! Input: the built and the target voxels of each layer as two image
//! channels (so `2·Z` channels of `Y`×`X`, the workspace sized to the
//! shape). Two 5×5 convolutions (8 and 32 channels), fully connected 512 and
//! 128, tanh everywhere; a logit per flat action of the workspace
//! ([`Placement::action_index`]) and a value. Invalid actions get logit −∞
//! before the softmax (Huang & Ontañón), so they have probability 0 and no
//! gradient flows through them.

use crate::env::BuildState;
use crate::grid::Dims;
use crate::rng::Rng;

use super::nn::{tanh, tanh_backward, Conv2d, Dense, Param};

/// Observation length for a workspace: 2 channels per layer.
pub fn observation_len(dims: Dims) -> usize {
    2 * dims.volume()
}

/// The observation of `state`: per layer z, channel 2z is the built voxels
/// and channel 2z+1 the target, each an image of y rows and x columns.
pub fn observe(state: &BuildState, out: &mut Vec<f32>) {
    let d = state.target.dims();
    let x = d.x as usize;
    out.clear();
    out.resize(observation_len(d), 0.0);
    let plane = x * d.y as usize;
    for c in state.target.voxels.iter() {
        let i = c[1] as usize * x + c[0] as usize;
        out[(2 * c[2] as usize + 1) * plane + i] = 1.0;
        if state.built.contains(c) {
            out[2 * c[2] as usize * plane + i] = 1.0;
        }
    }
    // Bricks may stick out of the target only under masks without T.
    for b in state.assembly.bricks() {
        for c in b.footprint.cells() {
            let i = c[1] as usize * x + c[0] as usize;
            out[2 * c[2] as usize * plane + i] = 1.0;
        }
    }
}

/// The paper's network for one workspace and library.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperNet {
    /// Workspace the network was built for.
    pub dims: Dims,
    /// Number of flat actions (logits).
    pub actions: usize,
    /// First convolution (2·Z → 8).
    pub conv1: Conv2d,
    /// Second convolution (8 → 32).
    pub conv2: Conv2d,
    /// 32·X·Y → 512.
    pub fc1: Dense,
    /// 512 → 128.
    pub fc2: Dense,
    /// 128 → actions.
    pub pi: Dense,
    /// 128 → 1.
    pub v: Dense,
}

/// What the forward pass keeps for the backward pass.
#[derive(Debug, Clone, Default)]
pub struct Activations {
    x: Vec<f32>,
    h1: Vec<f32>,
    h2: Vec<f32>,
    h3: Vec<f32>,
    h4: Vec<f32>,
    batch: usize,
}

/// Channels of the two convolutions and widths of the two hidden layers.
pub const PAPER_CHANNELS: [usize; 2] = [8, 32];
/// Hidden widths.
pub const PAPER_HIDDEN: [usize; 2] = [512, 128];
/// Convolution kernel side.
pub const PAPER_KERNEL: usize = 5;

impl PaperNet {
    /// A freshly initialised network for `dims` with `actions` logits.
    /// How many weights and biases the network of `dims` with `actions`
    /// logits has, without allocating them (`None` past `usize`): what a
    /// reader checks a file's tensors against before it builds the network.
    pub fn param_count(dims: Dims, actions: usize) -> Option<usize> {
        let (h, w, z) = (dims.y as usize, dims.x as usize, dims.z as usize);
        let [c1, c2] = PAPER_CHANNELS;
        let [f1, f2] = PAPER_HIDDEN;
        let k2 = PAPER_KERNEL * PAPER_KERNEL;
        let dense = |i: usize, o: usize| i.checked_mul(o)?.checked_add(o);
        let parts = [
            dense(2 * z * k2, c1)?,
            dense(c1 * k2, c2)?,
            dense(c2.checked_mul(h)?.checked_mul(w)?, f1)?,
            dense(f1, f2)?,
            dense(f2, actions)?,
            dense(f2, 1)?,
        ];
        parts.iter().try_fold(0usize, |a, &p| a.checked_add(p))
    }

    pub fn new(dims: Dims, actions: usize, seed: u64) -> Self {
        let mut rng = Rng::new(seed);
        let (h, w) = (dims.y as usize, dims.x as usize);
        let [c1, c2] = PAPER_CHANNELS;
        let [f1, f2] = PAPER_HIDDEN;
        PaperNet {
            dims,
            actions,
            conv1: Conv2d::new(2 * dims.z as usize, c1, PAPER_KERNEL, h, w, &mut rng),
            conv2: Conv2d::new(c1, c2, PAPER_KERNEL, h, w, &mut rng),
            fc1: Dense::new(c2 * h * w, f1, 1.0, &mut rng),
            fc2: Dense::new(f1, f2, 1.0, &mut rng),
            // Small initial logits: the first policy is near uniform.
            pi: Dense::new(f2, actions, 0.01, &mut rng),
            v: Dense::new(f2, 1, 1.0, &mut rng),
        }
    }

    /// Logits (batch×actions) and values (batch) for observations `x`.
    pub fn forward(&self, x: &[f32], batch: usize) -> (Vec<f32>, Vec<f32>, Activations) {
        let mut h1 = self.conv1.forward(x, batch);
        tanh(&mut h1);
        let mut h2 = self.conv2.forward(&h1, batch);
        tanh(&mut h2);
        let mut h3 = self.fc1.forward(&h2, batch);
        tanh(&mut h3);
        let mut h4 = self.fc2.forward(&h3, batch);
        tanh(&mut h4);
        let logits = self.pi.forward(&h4, batch);
        let values = self.v.forward(&h4, batch);
        (
            logits,
            values,
            Activations {
                x: x.to_vec(),
                h1,
                h2,
                h3,
                h4,
                batch,
            },
        )
    }

    /// Accumulates every parameter's gradient for the loss gradients
    /// `dlogits` and `dvalues` at the activations of a forward pass.
    pub fn backward(&mut self, a: &Activations, dlogits: &[f32], dvalues: &[f32]) {
        let b = a.batch;
        let mut d4 = self.pi.backward(&a.h4, dlogits, b, true);
        let dv = self.v.backward(&a.h4, dvalues, b, true);
        for (x, y) in d4.iter_mut().zip(&dv) {
            *x += y;
        }
        tanh_backward(&a.h4, &mut d4);
        let mut d3 = self.fc2.backward(&a.h3, &d4, b, true);
        tanh_backward(&a.h3, &mut d3);
        let mut d2 = self.fc1.backward(&a.h2, &d3, b, true);
        tanh_backward(&a.h2, &mut d2);
        let mut d1 = self.conv2.backward(&a.h1, &d2, b, true);
        tanh_backward(&a.h1, &mut d1);
        self.conv1.backward(&a.x, &d1, b, false);
    }

    /// Every parameter, in a fixed order (the policy file's).
    pub fn params(&mut self) -> Vec<&mut Param> {
        vec![
            &mut self.conv1.w,
            &mut self.conv1.b,
            &mut self.conv2.w,
            &mut self.conv2.b,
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

    /// Number of trainable values.
    pub fn parameter_count(&mut self) -> usize {
        self.params().iter().map(|p| p.w.len()).sum()
    }
}

/// The softmax of `logits` over the `valid` actions only (the mask): the
/// probability of each valid action, aligned with `valid`, and the log of the
/// normaliser.
pub fn masked_softmax(logits: &[f32], valid: &[u32]) -> (Vec<f32>, f32) {
    let max = valid
        .iter()
        .map(|&a| logits[a as usize])
        .fold(f32::NEG_INFINITY, f32::max);
    let exps: Vec<f32> = valid
        .iter()
        .map(|&a| (logits[a as usize] - max).exp())
        .collect();
    let sum: f32 = exps.iter().sum();
    let lse = max + sum.ln();
    (exps.into_iter().map(|e| e / sum).collect(), lse)
}

/// Samples an action index from the masked distribution (`u` uniform in
/// [0, 1)); returns the action and its log-probability.
pub fn sample(logits: &[f32], valid: &[u32], u: f64) -> (u32, f32) {
    let (p, lse) = masked_softmax(logits, valid);
    let mut acc = 0.0f64;
    for (i, &pi) in p.iter().enumerate() {
        acc += f64::from(pi);
        if u < acc {
            return (valid[i], logits[valid[i] as usize] - lse);
        }
    }
    let last = valid.len() - 1;
    (valid[last], logits[valid[last] as usize] - lse)
}

/// The most likely valid action (deployment by maximum likelihood).
pub fn greedy(logits: &[f32], valid: &[u32]) -> Option<u32> {
    valid
        .iter()
        .copied()
        .max_by(|&a, &b| logits[a as usize].total_cmp(&logits[b as usize]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_actions_get_no_probability() {
        let logits = [5.0, 1.0, 2.0, 9.0];
        let (p, lse) = masked_softmax(&logits, &[1, 2]);
        assert!((p[0] + p[1] - 1.0).abs() < 1e-6);
        assert!(p[1] > p[0]);
        assert!((lse - (1f32.exp() + 2f32.exp()).ln()).abs() < 1e-5);
        assert_eq!(greedy(&logits, &[0, 1, 2]), Some(0));
        assert_eq!(
            greedy(&logits, &[1, 2]),
            Some(2),
            "the masked 9 is never chosen"
        );
        for u in [0.0, 0.3, 0.99] {
            let (a, lp) = sample(&logits, &[1, 2], u);
            assert!(a == 1 || a == 2);
            assert!(lp < 0.0);
        }
    }

    #[test]
    fn backpropagation_through_the_whole_network_matches_finite_differences() {
        let d = Dims::new(3, 3, 1).unwrap();
        let mut net = PaperNet::new(d, 6, 11);
        // Larger output weights, so that every layer's gradient is well above
        // the finite differences' noise.
        net.pi = Dense::new(128, 6, 1.0, &mut Rng::new(5));
        let batch = 2;
        let x: Vec<f32> = (0..batch * observation_len(d))
            .map(|i| ((i * 7) % 5) as f32 / 4.0)
            .collect();
        let cl: Vec<f32> = (0..batch * 6).map(|i| (i as f32 * 0.9).sin()).collect();
        let cv = [0.7f32, -1.3];
        let loss = |n: &PaperNet| {
            let (l, v, _) = n.forward(&x, batch);
            l.iter().zip(&cl).map(|(a, b)| a * b).sum::<f32>()
                + v.iter().zip(&cv).map(|(a, b)| a * b).sum::<f32>()
        };
        let (_, _, acts) = net.forward(&x, batch);
        net.backward(&acts, &cl, &cv);
        crate::learn::network::assert_gradients(&mut net, loss, 3, 3e-2);
    }

    #[test]
    fn the_network_maps_an_observation_to_logits_and_a_value() {
        let d = Dims::new(4, 3, 2).unwrap();
        let mut net = PaperNet::new(d, 50, 7);
        let x = vec![0.5; observation_len(d)];
        let (l, v, _) = net.forward(&x, 1);
        assert_eq!((l.len(), v.len()), (50, 1));
        assert!(l.iter().all(|v| v.abs() < 1.0), "small initial logits");
        assert!(net.parameter_count() > 32 * 12 * 512);
    }
}
