//! A small neural-network kit for the policies: dense and 2D-convolution
//! layers with tanh, forward and backward passes over a batch, and Adam.
//! Matrix products go through `matrixmultiply`'s sgemm (pure Rust, SIMD where
//! the CPU has it, plain loops on wasm32), convolutions through im2col.
//!
//! Layout: a batch is row-major `[batch][features]`; an image is
//! `[channels][height][width]` (height = y, width = x).

use crate::rng::Rng;

/// `c = beta·c + a·b` for row-major `a` (m×k) and `b` (k×n), either of
/// them read transposed (`a_t`: `a` is stored k×m; `b_t`: `b` is stored n×k).
#[allow(clippy::too_many_arguments)]
pub fn gemm(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    a_t: bool,
    b: &[f32],
    b_t: bool,
    beta: f32,
    c: &mut [f32],
) {
    assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n);
    if m == 0 || n == 0 {
        return;
    }
    let (rsa, csa) = if a_t {
        (1, m as isize)
    } else {
        (k as isize, 1)
    };
    let (rsb, csb) = if b_t {
        (1, k as isize)
    } else {
        (n as isize, 1)
    };
    // SAFETY: the asserts above bound every index sgemm touches: rows and
    // columns of `a` (m×k), `b` (k×n) and `c` (m×n) with the strides given.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            rsa,
            csa,
            b.as_ptr(),
            rsb,
            csb,
            beta,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

/// A trainable tensor: values, the gradient being accumulated, and Adam's
/// moment estimates.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Values.
    pub w: Vec<f32>,
    /// Accumulated gradient.
    pub g: Vec<f32>,
    m: Vec<f32>,
    v: Vec<f32>,
}

impl Param {
    /// A tensor of `n` values drawn uniformly from ±`bound`.
    pub fn uniform(n: usize, bound: f32, rng: &mut Rng) -> Self {
        let w = (0..n)
            .map(|_| ((rng.unit() * 2.0 - 1.0) as f32) * bound)
            .collect();
        Param::from_values(w)
    }

    /// A tensor holding `w`.
    pub fn from_values(w: Vec<f32>) -> Self {
        let n = w.len();
        Param {
            w,
            g: vec![0.0; n],
            m: vec![0.0; n],
            v: vec![0.0; n],
        }
    }
}

/// Adam (Kingma & Ba) with bias correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adam {
    /// Learning rate.
    pub lr: f32,
    /// First-moment decay.
    pub beta1: f32,
    /// Second-moment decay.
    pub beta2: f32,
    /// Denominator guard.
    pub eps: f32,
    /// Steps taken.
    pub t: u32,
}

impl Adam {
    /// Adam with learning rate `lr` and the usual betas.
    pub fn new(lr: f32) -> Self {
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            t: 0,
        }
    }

    /// One update of every parameter from its gradient (then zeroed), after
    /// clipping the global gradient norm to `max_norm`.
    pub fn step(&mut self, params: &mut [&mut Param], max_norm: f32) {
        self.t += 1;
        let norm = params
            .iter()
            .map(|p| sum_of_squares(&p.g))
            .sum::<f32>()
            .sqrt();
        let scale = if norm > max_norm && norm > 0.0 {
            max_norm / norm
        } else {
            1.0
        };
        let (b1, b2) = (self.beta1, self.beta2);
        // Bias corrections folded into two factors: the loop below is the
        // whole optimiser's cost (millions of parameters for the paper
        // network), so it has no division but one and no bounds checks.
        let step = self.lr / (1.0 - b1.powi(self.t as i32));
        let unbias_v = 1.0 / (1.0 - b2.powi(self.t as i32));
        let eps = self.eps;
        for p in params.iter_mut() {
            let Param { w, g, m, v } = &mut **p;
            for (((w, g), m), v) in w.iter_mut().zip(g.iter_mut()).zip(m.iter_mut()).zip(v) {
                let gs = *g * scale;
                *m = b1 * *m + (1.0 - b1) * gs;
                *v = b2 * *v + (1.0 - b2) * gs * gs;
                *w -= step * *m / ((*v * unbias_v).sqrt() + eps);
                *g = 0.0;
            }
        }
    }
}

/// Σ x², in eight lanes the compiler vectorises (a single running sum is a
/// chain of dependent additions).
fn sum_of_squares(x: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let chunks = x.chunks_exact(8);
    let tail: f32 = chunks.remainder().iter().map(|g| g * g).sum();
    for c in chunks {
        for l in 0..8 {
            lanes[l] += c[l] * c[l];
        }
    }
    lanes.iter().sum::<f32>() + tail
}

/// A fully connected layer `y = x·Wᵀ + b` (`W` is out×in).
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    /// Inputs per sample.
    pub inputs: usize,
    /// Outputs per sample.
    pub outputs: usize,
    /// Weights, out×in.
    pub w: Param,
    /// Biases.
    pub b: Param,
}

impl Dense {
    /// A layer with LeCun-uniform weights scaled by `gain` and zero biases.
    pub fn new(inputs: usize, outputs: usize, gain: f32, rng: &mut Rng) -> Self {
        let bound = gain * (3.0 / inputs.max(1) as f32).sqrt();
        Dense {
            inputs,
            outputs,
            w: Param::uniform(inputs * outputs, bound, rng),
            b: Param::from_values(vec![0.0; outputs]),
        }
    }

    /// `y` (batch×out) for `x` (batch×in).
    pub fn forward(&self, x: &[f32], batch: usize) -> Vec<f32> {
        let mut y = Vec::with_capacity(batch * self.outputs);
        for _ in 0..batch {
            y.extend_from_slice(&self.b.w);
        }
        gemm(
            batch,
            self.inputs,
            self.outputs,
            x,
            false,
            &self.w.w,
            true,
            1.0,
            &mut y,
        );
        y
    }

    /// Accumulates the gradients for output gradient `dy` at input `x`;
    /// returns the input gradient when `want_dx`.
    pub fn backward(&mut self, x: &[f32], dy: &[f32], batch: usize, want_dx: bool) -> Vec<f32> {
        // dW (out×in) += dyᵀ (out×batch) · x (batch×in).
        gemm(
            self.outputs,
            batch,
            self.inputs,
            dy,
            true,
            x,
            false,
            1.0,
            &mut self.w.g,
        );
        for r in dy.chunks_exact(self.outputs) {
            for (g, d) in self.b.g.iter_mut().zip(r) {
                *g += d;
            }
        }
        if !want_dx {
            return Vec::new();
        }
        // dx (batch×in) = dy (batch×out) · W (out×in).
        let mut dx = vec![0.0; batch * self.inputs];
        gemm(
            batch,
            self.outputs,
            self.inputs,
            dy,
            false,
            &self.w.w,
            false,
            0.0,
            &mut dx,
        );
        dx
    }
}

/// A 2D convolution with a square kernel, stride 1 and "same" zero padding.
#[derive(Debug, Clone, PartialEq)]
pub struct Conv2d {
    /// Input channels.
    pub channels_in: usize,
    /// Output channels.
    pub channels_out: usize,
    /// Kernel side (odd).
    pub kernel: usize,
    /// Image height.
    pub height: usize,
    /// Image width.
    pub width: usize,
    /// Weights, out × (in·k·k).
    pub w: Param,
    /// Biases, per output channel.
    pub b: Param,
}

impl Conv2d {
    /// A convolution over `height`×`width` images.
    pub fn new(
        channels_in: usize,
        channels_out: usize,
        kernel: usize,
        height: usize,
        width: usize,
        rng: &mut Rng,
    ) -> Self {
        let fan_in = channels_in * kernel * kernel;
        let bound = (3.0 / fan_in.max(1) as f32).sqrt();
        Conv2d {
            channels_in,
            channels_out,
            kernel,
            height,
            width,
            w: Param::uniform(channels_out * fan_in, bound, rng),
            b: Param::from_values(vec![0.0; channels_out]),
        }
    }

    /// Values per input sample.
    pub fn input_len(&self) -> usize {
        self.channels_in * self.height * self.width
    }

    /// Values per output sample.
    pub fn output_len(&self) -> usize {
        self.channels_out * self.height * self.width
    }

    /// Columns `lo..hi` of an output row whose source column is
    /// `x + kx − pad` stays inside the image.
    fn span(&self, kx: usize) -> (usize, usize) {
        let (w, pad) = (self.width as isize, (self.kernel / 2) as isize);
        let shift = kx as isize - pad;
        let lo = (-shift).clamp(0, w) as usize;
        let hi = (w - shift).clamp(0, w) as usize;
        (lo, hi.max(lo))
    }

    /// The im2col matrix of one sample: (in·k·k) × (h·w).
    fn im2col(&self, x: &[f32]) -> Vec<f32> {
        let (h, w, k) = (self.height, self.width, self.kernel);
        let pad = k / 2;
        let hw = h * w;
        let mut col = vec![0.0; self.channels_in * k * k * hw];
        for c in 0..self.channels_in {
            let img = &x[c * hw..(c + 1) * hw];
            for ky in 0..k {
                for kx in 0..k {
                    let row = ((c * k + ky) * k + kx) * hw;
                    let (lo, hi) = self.span(kx);
                    if lo == hi {
                        // The kernel column misses the image (kernel wider
                        // than the image).
                        continue;
                    }
                    for y in 0..h {
                        let Some(sy) = (y + ky).checked_sub(pad).filter(|&sy| sy < h) else {
                            continue;
                        };
                        // Source columns lo + kx − pad .. hi + kx − pad.
                        let src = sy * w + lo + kx - pad;
                        col[row + y * w + lo..row + y * w + hi]
                            .copy_from_slice(&img[src..src + hi - lo]);
                    }
                }
            }
        }
        col
    }

    /// Adds the im2col gradient `dcol` back onto the image gradient `dx`.
    fn col2im(&self, dcol: &[f32], dx: &mut [f32]) {
        let (h, w, k) = (self.height, self.width, self.kernel);
        let pad = k / 2;
        let hw = h * w;
        for c in 0..self.channels_in {
            let img = &mut dx[c * hw..(c + 1) * hw];
            for ky in 0..k {
                for kx in 0..k {
                    let row = ((c * k + ky) * k + kx) * hw;
                    let (lo, hi) = self.span(kx);
                    if lo == hi {
                        // The kernel column misses the image (kernel wider
                        // than the image).
                        continue;
                    }
                    for y in 0..h {
                        let Some(sy) = (y + ky).checked_sub(pad).filter(|&sy| sy < h) else {
                            continue;
                        };
                        let dst = sy * w + lo + kx - pad;
                        for (d, g) in img[dst..dst + hi - lo]
                            .iter_mut()
                            .zip(&dcol[row + y * w + lo..row + y * w + hi])
                        {
                            *d += g;
                        }
                    }
                }
            }
        }
    }

    /// The output (batch × out·h·w) for `x` (batch × in·h·w).
    pub fn forward(&self, x: &[f32], batch: usize) -> Vec<f32> {
        let hw = self.height * self.width;
        let kk = self.channels_in * self.kernel * self.kernel;
        let mut y = vec![0.0; batch * self.output_len()];
        for s in 0..batch {
            let col = self.im2col(&x[s * self.input_len()..(s + 1) * self.input_len()]);
            let out = &mut y[s * self.output_len()..(s + 1) * self.output_len()];
            for (o, chunk) in out.chunks_exact_mut(hw).enumerate() {
                chunk.iter_mut().for_each(|v| *v = self.b.w[o]);
            }
            gemm(
                self.channels_out,
                kk,
                hw,
                &self.w.w,
                false,
                &col,
                false,
                1.0,
                out,
            );
        }
        y
    }

    /// Accumulates the gradients for `dy` at input `x`; returns the input
    /// gradient when `want_dx`.
    pub fn backward(&mut self, x: &[f32], dy: &[f32], batch: usize, want_dx: bool) -> Vec<f32> {
        let hw = self.height * self.width;
        let kk = self.channels_in * self.kernel * self.kernel;
        let mut dx = if want_dx {
            vec![0.0; batch * self.input_len()]
        } else {
            Vec::new()
        };
        let mut dcol = vec![0.0; kk * hw];
        for s in 0..batch {
            let col = self.im2col(&x[s * self.input_len()..(s + 1) * self.input_len()]);
            let d = &dy[s * self.output_len()..(s + 1) * self.output_len()];
            // dW (out×kk) += d (out×hw) · colᵀ (hw×kk).
            gemm(
                self.channels_out,
                hw,
                kk,
                d,
                false,
                &col,
                true,
                1.0,
                &mut self.w.g,
            );
            for (o, chunk) in d.chunks_exact(hw).enumerate() {
                self.b.g[o] += chunk.iter().sum::<f32>();
            }
            if want_dx {
                // dcol (kk×hw) = Wᵀ (kk×out) · d (out×hw).
                gemm(
                    kk,
                    self.channels_out,
                    hw,
                    &self.w.w,
                    true,
                    d,
                    false,
                    0.0,
                    &mut dcol,
                );
                self.col2im(
                    &dcol,
                    &mut dx[s * self.input_len()..(s + 1) * self.input_len()],
                );
            }
        }
        dx
    }
}

/// tanh in place.
pub fn tanh(x: &mut [f32]) {
    x.iter_mut().for_each(|v| *v = v.tanh());
}

/// The gradient through tanh: `dy · (1 − y²)` for outputs `y`.
pub fn tanh_backward(y: &[f32], dy: &mut [f32]) {
    for (d, &v) in dy.iter_mut().zip(y) {
        *d *= 1.0 - v * v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f32 = 1e-2;

    fn close(analytic: f32, numeric: f32, what: &str) {
        assert!(
            (analytic - numeric).abs() <= 2e-2 * (1.0 + numeric.abs()),
            "{what}: analytic {analytic} vs numeric {numeric}"
        );
    }

    /// Checks `grad` against central differences of `loss` in `values`
    /// (`values` is changed and restored through `set`).
    fn check<T>(
        model: &mut T,
        grad: &[f32],
        n: usize,
        set: impl Fn(&mut T, usize, Option<f32>) -> f32,
        loss: impl Fn(&T) -> f32,
        what: &str,
    ) {
        for i in (0..n).step_by((n / 7).max(1)) {
            let w0 = set(model, i, None);
            set(model, i, Some(w0 + H));
            let up = loss(model);
            set(model, i, Some(w0 - H));
            let down = loss(model);
            set(model, i, Some(w0));
            close(grad[i], (up - down) / (2.0 * H), &format!("{what}[{i}]"));
        }
    }

    #[test]
    fn gemm_matches_a_plain_product_in_every_transposition() {
        let (m, k, n) = (3, 4, 5);
        let a: Vec<f32> = (0..m * k).map(|i| i as f32 * 0.5 - 2.0).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32).sin()).collect();
        let at: Vec<f32> = (0..k * m).map(|i| a[(i % m) * k + i / m]).collect();
        let bt: Vec<f32> = (0..n * k).map(|i| b[(i % k) * n + i / k]).collect();
        let mut want = vec![0.0f32; m * n];
        for i in 0..m {
            for j in 0..n {
                want[i * n + j] = (0..k).map(|l| a[i * k + l] * b[l * n + j]).sum();
            }
        }
        for (aa, a_t) in [(&a, false), (&at, true)] {
            for (bb, b_t) in [(&b, false), (&bt, true)] {
                let mut c = vec![1.0f32; m * n];
                gemm(m, k, n, aa, a_t, bb, b_t, 0.0, &mut c);
                for (x, y) in c.iter().zip(&want) {
                    assert!((x - y).abs() < 1e-4, "{a_t} {b_t}: {x} vs {y}");
                }
            }
        }
    }

    /// `set(model, i, Some(v))` stores `v` at index `i`; every call returns
    /// the value before it.
    fn setter<T>(pick: fn(&mut T) -> &mut Vec<f32>) -> impl Fn(&mut T, usize, Option<f32>) -> f32 {
        move |l, i, v| {
            let w = pick(l);
            let old = w[i];
            if let Some(v) = v {
                w[i] = v;
            }
            old
        }
    }

    #[test]
    fn dense_and_tanh_gradients_match_finite_differences() {
        let mut rng = Rng::new(1);
        let mut layer = Dense::new(6, 4, 1.0, &mut rng);
        let x: Vec<f32> = (0..3 * 6).map(|i| (i as f32 * 0.37).cos()).collect();
        let loss = |l: &Dense| {
            let mut y = l.forward(&x, 3);
            tanh(&mut y);
            0.5 * y.iter().map(|v| v * v).sum::<f32>()
        };
        let mut y = layer.forward(&x, 3);
        tanh(&mut y);
        let mut dy = y.clone();
        tanh_backward(&y, &mut dy);
        let dx = layer.backward(&x, &dy, 3, true);
        let (gw, gb) = (layer.w.g.clone(), layer.b.g.clone());
        check(
            &mut layer,
            &gw,
            gw.len(),
            setter(|l: &mut Dense| &mut l.w.w),
            loss,
            "w",
        );
        check(
            &mut layer,
            &gb,
            gb.len(),
            setter(|l: &mut Dense| &mut l.b.w),
            loss,
            "b",
        );
        for i in [0, 5, 11, 17] {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[i] += H;
            xm[i] -= H;
            let f = |x: &[f32]| {
                let mut y = layer.forward(x, 3);
                tanh(&mut y);
                0.5 * y.iter().map(|v| v * v).sum::<f32>()
            };
            close(dx[i], (f(&xp) - f(&xm)) / (2.0 * H), &format!("x[{i}]"));
        }
    }

    #[test]
    fn conv_gradients_match_finite_differences() {
        // A kernel inside the image, and one wider than a 1-wide image.
        for (k, h, w) in [(3, 4, 5), (5, 2, 1)] {
            conv_gradient_case(k, h, w);
        }
    }

    fn conv_gradient_case(k: usize, h: usize, w: usize) {
        let mut rng = Rng::new(2);
        let mut conv = Conv2d::new(2, 3, k, h, w, &mut rng);
        let batch = 2;
        let x: Vec<f32> = (0..batch * 2 * h * w)
            .map(|i| (i as f32 * 0.71).sin())
            .collect();
        let loss = |c: &Conv2d| {
            let y = c.forward(&x, batch);
            0.5 * y.iter().map(|v| v * v).sum::<f32>()
        };
        let y = conv.forward(&x, batch);
        let dx = conv.backward(&x, &y, batch, true);
        let (gw, gb) = (conv.w.g.clone(), conv.b.g.clone());
        check(
            &mut conv,
            &gw,
            gw.len(),
            setter(|c: &mut Conv2d| &mut c.w.w),
            loss,
            "w",
        );
        check(
            &mut conv,
            &gb,
            gb.len(),
            setter(|c: &mut Conv2d| &mut c.b.w),
            loss,
            "b",
        );
        for i in [0, 7, 19, 23, 40, 79].into_iter().filter(|&i| i < x.len()) {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[i] += H;
            xm[i] -= H;
            let f = |x: &[f32]| 0.5 * conv.forward(x, batch).iter().map(|v| v * v).sum::<f32>();
            close(dx[i], (f(&xp) - f(&xm)) / (2.0 * H), &format!("x[{i}]"));
        }
    }

    #[test]
    fn conv_forward_is_a_zero_padded_convolution() {
        // Kernels smaller and larger than the image (the paper's 5×5 over a
        // 3-wide workspace), against the convolution written out.
        for (k, h, w) in [(3, 4, 5), (5, 3, 2), (5, 2, 1), (5, 1, 3), (5, 6, 7)] {
            let (cin, cout, batch) = (2, 3, 2);
            let conv = Conv2d::new(cin, cout, k, h, w, &mut Rng::new(k as u64));
            let x: Vec<f32> = (0..batch * cin * h * w)
                .map(|i| (i as f32 * 0.37).cos())
                .collect();
            let y = conv.forward(&x, batch);
            let pad = (k / 2) as isize;
            for s in 0..batch {
                for o in 0..cout {
                    for yy in 0..h {
                        for xx in 0..w {
                            let mut want = conv.b.w[o];
                            for c in 0..cin {
                                for ky in 0..k {
                                    for kx in 0..k {
                                        let sy = yy as isize + ky as isize - pad;
                                        let sx = xx as isize + kx as isize - pad;
                                        if sy < 0 || sx < 0 || sy >= h as isize || sx >= w as isize
                                        {
                                            continue;
                                        }
                                        let wi = ((o * cin + c) * k + ky) * k + kx;
                                        let xi =
                                            ((s * cin + c) * h + sy as usize) * w + sx as usize;
                                        want += conv.w.w[wi] * x[xi];
                                    }
                                }
                            }
                            let got = y[((s * cout + o) * h + yy) * w + xx];
                            assert!((got - want).abs() < 1e-4, "k{k} {h}×{w}: {got} vs {want}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn adam_minimises_a_quadratic() {
        let mut p = Param::from_values(vec![3.0, -2.0]);
        let mut opt = Adam::new(0.1);
        for _ in 0..300 {
            p.g = p.w.iter().map(|w| 2.0 * w).collect();
            opt.step(&mut [&mut p], 1e9);
        }
        assert!(p.w.iter().all(|w| w.abs() < 1e-2), "{:?}", p.w);
        assert!(p.g.iter().all(|&g| g == 0.0), "gradients are zeroed");
    }
}
