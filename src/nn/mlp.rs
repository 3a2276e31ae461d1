//! Fully connected network (tanh hidden layers, linear output) with all parameters in
//! one flat vector, so optimizers and gradients work on plain slices.

use rand::Rng;
use rand_distr::StandardNormal;

use super::tanh::fast_tanh;

/// Why a list of layer sizes (and optionally a parameter vector) cannot form an [`Mlp`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MlpShapeError {
    /// Fewer than two sizes: there is no layer.
    #[error("an MLP needs at least an input and an output size, got sizes {0:?}")]
    TooFewSizes(Vec<usize>),
    /// A layer of width zero.
    #[error("layer sizes must be positive, got {0:?}")]
    ZeroSize(Vec<usize>),
    /// The parameter vector does not match the sizes.
    #[error("layer sizes {sizes:?} need {expected} parameters, got {actual}")]
    ParamCount {
        /// The requested layer sizes.
        sizes: Vec<usize>,
        /// Parameters those sizes need.
        expected: usize,
        /// Parameters supplied.
        actual: usize,
    },
}

/// Where one linear layer lives in the flat parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layer {
    n_in: usize,
    n_out: usize,
    /// Start of the row-major `[n_out, n_in]` weight; the `[n_out]` bias follows it.
    offset: usize,
}

impl Layer {
    fn weight_range(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.n_out * self.n_in
    }

    fn bias_range(&self) -> std::ops::Range<usize> {
        let start = self.offset + self.n_out * self.n_in;
        start..start + self.n_out
    }
}

fn layout(sizes: &[usize]) -> Result<(Vec<Layer>, usize), MlpShapeError> {
    if sizes.len() < 2 {
        return Err(MlpShapeError::TooFewSizes(sizes.to_vec()));
    }
    if sizes.contains(&0) {
        return Err(MlpShapeError::ZeroSize(sizes.to_vec()));
    }
    let mut offset = 0;
    let layers = sizes
        .windows(2)
        .map(|pair| {
            let layer = Layer {
                n_in: pair[0],
                n_out: pair[1],
                offset,
            };
            offset = layer.bias_range().end;
            layer
        })
        .collect();
    Ok((layers, offset))
}

/// Multi-layer perceptron: `Linear -> tanh -> ... -> Linear`, f32.
///
/// Parameters are one flat vector; per layer the weight is row-major `[out, in]`
/// (PyTorch's `nn.Linear.weight` layout) followed by the bias `[out]`.
/// Gradients from [`Mlp::backward`] use the same layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    sizes: Vec<usize>,
    layers: Vec<Layer>,
    params: Vec<f32>,
}

impl Mlp {
    /// Creates a network with CleanRL-style orthogonal weights (gain `sqrt(2)` on hidden
    /// layers, `output_gain` on the last, e.g. 0.01 for policy logits and 1.0 for a value
    /// head) and zero biases. The result depends only on the rng's state.
    ///
    /// # Panics
    /// If `sizes` has fewer than two entries or a zero entry.
    pub fn new(sizes: &[usize], output_gain: f32, rng: &mut impl Rng) -> Mlp {
        let (layers, n_params) = layout(sizes).unwrap_or_else(|e| panic!("{e}"));
        let mut params = vec![0.0; n_params];
        let last = layers.len() - 1;
        for (index, layer) in layers.iter().enumerate() {
            let gain = if index == last {
                output_gain
            } else {
                std::f32::consts::SQRT_2
            };
            let weight = &mut params[layer.weight_range()];
            orthogonal_into(weight, layer.n_out, layer.n_in, gain, rng);
        }
        Mlp {
            sizes: sizes.to_vec(),
            layers,
            params,
        }
    }

    /// Builds a network from layer sizes and a flat parameter vector in this type's layout.
    pub fn from_params(sizes: &[usize], params: Vec<f32>) -> Result<Mlp, MlpShapeError> {
        let (layers, n_params) = layout(sizes)?;
        if params.len() != n_params {
            return Err(MlpShapeError::ParamCount {
                sizes: sizes.to_vec(),
                expected: n_params,
                actual: params.len(),
            });
        }
        Ok(Mlp {
            sizes: sizes.to_vec(),
            layers,
            params,
        })
    }

    /// All parameters, flat.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// All parameters, flat and mutable (for an optimizer step).
    pub fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    /// Layer widths, input first, output last.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Length of the flat parameter (and gradient) vector.
    pub fn n_params(&self) -> usize {
        self.params.len()
    }

    /// Width of one input row.
    pub fn input_size(&self) -> usize {
        self.sizes[0]
    }

    /// Width of one output row.
    pub fn output_size(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    /// Number of linear layers (`sizes().len() - 1`).
    pub fn n_layers(&self) -> usize {
        self.layers.len()
    }

    /// Weight (row-major `[out, in]`) and bias (`[out]`) of linear layer `index`.
    ///
    /// # Panics
    /// If `index >= n_layers()`.
    pub fn layer_weight_and_bias(&self, index: usize) -> (&[f32], &[f32]) {
        let layer = self.layers[index];
        (
            &self.params[layer.weight_range()],
            &self.params[layer.bias_range()],
        )
    }

    /// Forward pass on `batch` row-major input rows; returns the `[batch, output_size]`
    /// output, stored in `cache` together with what [`Mlp::backward`] needs.
    ///
    /// # Panics
    /// If `input.len() != batch * input_size()`.
    pub fn forward<'a>(&self, input: &[f32], batch: usize, cache: &'a mut MlpCache) -> &'a [f32] {
        assert_eq!(
            input.len(),
            batch * self.input_size(),
            "input length must be batch * input_size"
        );
        cache.prepare(self, batch);
        let last = self.layers.len() - 1;
        for (index, layer) in self.layers.iter().enumerate() {
            let (previous, current) = cache.activations.split_at_mut(index);
            let x = if index == 0 {
                input
            } else {
                &previous[index - 1]
            };
            let y = &mut current[0];
            if batch == 0 {
                continue;
            }
            // y = x · Wᵀ, reading W [out, in] through strides instead of transposing it.
            gemm(
                MatRef::row_major(x, batch, layer.n_in),
                MatRef::transposed(&self.params[layer.weight_range()], layer.n_out, layer.n_in),
                0.0,
                y,
            );
            let bias = &self.params[layer.bias_range()];
            for row in y.chunks_exact_mut(layer.n_out) {
                if index == last {
                    row.iter_mut().zip(bias).for_each(|(v, b)| *v += b);
                } else {
                    row.iter_mut()
                        .zip(bias)
                        .for_each(|(v, b)| *v = fast_tanh(*v + b));
                }
            }
        }
        &cache.activations[last]
    }

    /// Backward pass for the batch of the last [`Mlp::forward`] into `cache`: given
    /// dLoss/dOutput (`[batch, output_size]`), ADDS dLoss/dParams into `grad`
    /// (same layout as [`Mlp::params`]). `input` must be the same input as that forward.
    ///
    /// The cache is mutable only for its gradient scratch buffers.
    ///
    /// # Panics
    /// If any length disagrees with the network and the cached batch.
    pub fn backward(
        &self,
        input: &[f32],
        cache: &mut MlpCache,
        d_output: &[f32],
        grad: &mut [f32],
    ) {
        let batch = cache.batch;
        assert_eq!(grad.len(), self.n_params(), "grad length must be n_params");
        assert_eq!(
            input.len(),
            batch * self.input_size(),
            "input is not the cached batch"
        );
        assert_eq!(
            d_output.len(),
            batch * self.output_size(),
            "d_output is not the cached batch"
        );
        assert!(
            cache.activations.len() == self.layers.len()
                && cache
                    .activations
                    .iter()
                    .zip(&self.layers)
                    .all(|(a, layer)| a.len() == batch * layer.n_out),
            "cache was not filled by a forward of this network"
        );
        if batch == 0 {
            return;
        }
        let MlpCache {
            activations,
            delta,
            next_delta,
            ..
        } = cache;
        let last = self.layers.len() - 1;
        for index in (0..self.layers.len()).rev() {
            let layer = self.layers[index];
            // Gradient w.r.t. this layer's pre-activation; the output layer is linear.
            let g: &[f32] = if index == last {
                d_output
            } else {
                &delta[..batch * layer.n_out]
            };
            let x = if index == 0 {
                input
            } else {
                &activations[index - 1][..]
            };
            // dW += Gᵀ · x
            gemm(
                MatRef::transposed(g, batch, layer.n_out),
                MatRef::row_major(x, batch, layer.n_in),
                1.0,
                &mut grad[layer.weight_range()],
            );
            let d_bias = &mut grad[layer.bias_range()];
            for row in g.chunks_exact(layer.n_out) {
                d_bias.iter_mut().zip(row).for_each(|(d, g)| *d += g);
            }
            if index > 0 {
                // dx = G · W, then through tanh using its stored output: 1 - y².
                let dx = &mut next_delta[..batch * layer.n_in];
                gemm(
                    MatRef::row_major(g, batch, layer.n_out),
                    MatRef::row_major(&self.params[layer.weight_range()], layer.n_out, layer.n_in),
                    0.0,
                    dx,
                );
                dx.iter_mut().zip(x).for_each(|(d, y)| *d *= 1.0 - y * y);
                std::mem::swap(delta, next_delta);
            }
        }
    }

    /// Forward pass for one input row without touching a batch cache; `scratch` is grown
    /// once and reused, so repeated calls do not allocate. Matches [`Mlp::forward`] up to
    /// float summation order.
    ///
    /// # Panics
    /// If `input.len() != input_size()`.
    pub fn forward_one<'a>(&self, input: &[f32], scratch: &'a mut Vec<f32>) -> &'a [f32] {
        assert_eq!(
            input.len(),
            self.input_size(),
            "input length must be input_size"
        );
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { self.forward_one_avx2(input, scratch) };
        }
        self.forward_one_portable(input, scratch)
    }

    /// [`Mlp::forward_one`] compiled for AVX2: the same operations in the
    /// same order on wider registers, so the same bits, in about half the
    /// time (`cargo bench --bench ppo_update`, "policy forward_one").
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn forward_one_avx2<'a>(&self, input: &[f32], scratch: &'a mut Vec<f32>) -> &'a [f32] {
        self.forward_one_portable(input, scratch)
    }

    #[inline(always)]
    fn forward_one_portable<'a>(&self, input: &[f32], scratch: &'a mut Vec<f32>) -> &'a [f32] {
        let width = self.sizes[1..].iter().copied().max().unwrap_or(0);
        scratch.resize(2 * width, 0.0);
        let (front, back) = scratch.split_at_mut(width);
        let last = self.layers.len() - 1;
        for (index, layer) in self.layers.iter().enumerate() {
            // Ping-pong: even layers write `front`, odd layers write `back`.
            let (read, write) = if index.is_multiple_of(2) {
                (&*back, &mut *front)
            } else {
                (&*front, &mut *back)
            };
            let x = if index == 0 {
                input
            } else {
                &read[..layer.n_in]
            };
            let weight = &self.params[layer.weight_range()];
            let bias = &self.params[layer.bias_range()];
            let y = &mut write[..layer.n_out];
            for ((out, w_row), b) in y.iter_mut().zip(weight.chunks_exact(layer.n_in)).zip(bias) {
                *out = dot(w_row, x) + b;
            }
            // A separate pass over the layer lets the compiler evaluate
            // eight tanh at once; each value is the same as one by one.
            if index != last {
                y.iter_mut().for_each(|v| *v = fast_tanh(*v));
            }
        }
        let start = if last.is_multiple_of(2) { 0 } else { width };
        &scratch[start..start + self.output_size()]
    }
}

/// Activations of the last batched forward plus scratch for the backward pass. Buffers
/// only grow, so once sized for the largest batch no call allocates. One cache per network
/// (or reuse it for another network of any shape; it re-sizes).
#[derive(Debug, Clone, Default)]
pub struct MlpCache {
    batch: usize,
    /// Output of every layer (post-tanh for hidden layers), `[batch, n_out]` each.
    activations: Vec<Vec<f32>>,
    delta: Vec<f32>,
    next_delta: Vec<f32>,
}

impl MlpCache {
    /// An empty cache; it sizes itself on first use.
    pub fn new() -> MlpCache {
        MlpCache::default()
    }

    /// Batch size of the last forward.
    pub fn batch(&self) -> usize {
        self.batch
    }

    fn prepare(&mut self, net: &Mlp, batch: usize) {
        self.batch = batch;
        self.activations.resize_with(net.layers.len(), Vec::new);
        for (buffer, layer) in self.activations.iter_mut().zip(&net.layers) {
            buffer.resize(batch * layer.n_out, 0.0);
        }
        let widest_hidden = net.sizes[1..net.sizes.len() - 1]
            .iter()
            .copied()
            .max()
            .unwrap_or(0);
        self.delta.resize(batch * widest_hidden, 0.0);
        self.next_delta.resize(batch * widest_hidden, 0.0);
    }
}

/// Dot product with independent accumulators so the compiler can vectorize it despite
/// strict float ordering.
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    const LANES: usize = 8;
    let mut acc = [0.0f32; LANES];
    let a_chunks = a.chunks_exact(LANES);
    let b_chunks = b.chunks_exact(LANES);
    let tail: f32 = a_chunks
        .remainder()
        .iter()
        .zip(b_chunks.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (ca, cb) in a_chunks.zip(b_chunks) {
        for lane in 0..LANES {
            acc[lane] += ca[lane] * cb[lane];
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// Read-only strided view of a matrix inside a slice.
struct MatRef<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    row_stride: usize,
    col_stride: usize,
}

impl<'a> MatRef<'a> {
    /// The row-major `[rows, cols]` matrix stored in `data`.
    fn row_major(data: &'a [f32], rows: usize, cols: usize) -> MatRef<'a> {
        MatRef {
            data,
            rows,
            cols,
            row_stride: cols,
            col_stride: 1,
        }
    }

    /// The transpose of the row-major `[stored_rows, stored_cols]` matrix in `data`.
    fn transposed(data: &'a [f32], stored_rows: usize, stored_cols: usize) -> MatRef<'a> {
        MatRef {
            data,
            rows: stored_cols,
            cols: stored_rows,
            row_stride: 1,
            col_stride: stored_cols,
        }
    }

    fn fits(&self) -> bool {
        self.rows > 0
            && self.cols > 0
            && (self.rows - 1) * self.row_stride + (self.cols - 1) * self.col_stride
                < self.data.len()
    }
}

/// `c = a · b + beta · c` with `c` row-major `[a.rows, b.cols]` (contents ignored when
/// `beta == 0`). Bounds are checked here so the unsafe call cannot read or write outside
/// the slices.
fn gemm(a: MatRef, b: MatRef, beta: f32, c: &mut [f32]) {
    assert!(a.fits() && b.fits(), "matrix view exceeds its slice");
    assert_eq!(a.cols, b.rows, "inner dimensions differ");
    assert_eq!(c.len(), a.rows * b.cols, "output has the wrong size");
    // SAFETY: `fits` proves every element of `a` and `b` addressed by (rows, cols, strides)
    // is inside its slice; `c` holds exactly `a.rows * b.cols` row-major elements with
    // non-aliasing strides (b.cols, 1), and `&mut` guarantees it does not overlap `a`/`b`.
    unsafe {
        matrixmultiply::sgemm(
            a.rows,
            a.cols,
            b.cols,
            1.0,
            a.data.as_ptr(),
            a.row_stride as isize,
            a.col_stride as isize,
            b.data.as_ptr(),
            b.row_stride as isize,
            b.col_stride as isize,
            beta,
            c.as_mut_ptr(),
            b.cols as isize,
            1,
        );
    }
}

/// Fills the row-major `[n_out, n_in]` `weight` with `gain` times a (semi-)orthogonal matrix,
/// like `torch.nn.init.orthogonal_`: Gram–Schmidt (in f64) on the columns of a Gaussian
/// matrix, which equals QR with R's diagonal made positive.
fn orthogonal_into(weight: &mut [f32], n_out: usize, n_in: usize, gain: f32, rng: &mut impl Rng) {
    // Orthonormalize the `short` vectors of length `long`; they become the rows of W when
    // W is wide and its columns when W is tall.
    let (long, short) = (n_out.max(n_in), n_out.min(n_in));
    let mut vectors: Vec<f64> = (0..long * short)
        .map(|_| rng.sample::<f64, _>(StandardNormal))
        .collect();
    for j in 0..short {
        let (done, rest) = vectors.split_at_mut(j * long);
        let v = &mut rest[..long];
        for q in done.chunks_exact(long) {
            let projection: f64 = q.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
            v.iter_mut().zip(q).for_each(|(x, q)| *x -= projection * q);
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        v.iter_mut().for_each(|x| *x /= norm);
    }
    for o in 0..n_out {
        for i in 0..n_in {
            let value = if n_out >= n_in {
                vectors[i * long + o]
            } else {
                vectors[o * long + i]
            };
            weight[o * n_in + i] = gain * value as f32;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    /// f64 reference forward of `net` with exact tanh, optionally with perturbed parameters.
    pub(crate) fn reference_forward(
        sizes: &[usize],
        params: &[f64],
        input: &[f64],
        batch: usize,
    ) -> Vec<f64> {
        let mut x = input.to_vec();
        let mut offset = 0;
        let n_layers = sizes.len() - 1;
        for l in 0..n_layers {
            let (n_in, n_out) = (sizes[l], sizes[l + 1]);
            let w = &params[offset..offset + n_out * n_in];
            let b = &params[offset + n_out * n_in..offset + n_out * n_in + n_out];
            offset += n_out * n_in + n_out;
            let mut y = vec![0.0; batch * n_out];
            for r in 0..batch {
                for o in 0..n_out {
                    let mut s = b[o];
                    for i in 0..n_in {
                        s += w[o * n_in + i] * x[r * n_in + i];
                    }
                    y[r * n_out + o] = if l + 1 < n_layers { s.tanh() } else { s };
                }
            }
            x = y;
        }
        x
    }

    /// Random network with non-zero biases so bias gradients are exercised.
    pub(crate) fn random_net(sizes: &[usize], seed: u64) -> Mlp {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut net = Mlp::new(sizes, 1.0, &mut rng);
        for p in net.params_mut() {
            *p += rng.gen_range(-0.3..0.3);
        }
        net
    }

    pub(crate) fn random_vec(len: usize, scale: f32, seed: u64) -> Vec<f32> {
        let mut rng = Pcg64::seed_from_u64(seed);
        (0..len).map(|_| rng.gen_range(-scale..scale)).collect()
    }

    pub(crate) fn to_f64(values: &[f32]) -> Vec<f64> {
        values.iter().map(|&v| v as f64).collect()
    }

    /// Central differences of `loss` in f64 w.r.t. every entry of `params`.
    pub(crate) fn numerical_gradient(params: &[f64], loss: impl Fn(&[f64]) -> f64) -> Vec<f64> {
        let h = 1e-6;
        let mut shifted = params.to_vec();
        (0..params.len())
            .map(|i| {
                shifted[i] = params[i] + h;
                let up = loss(&shifted);
                shifted[i] = params[i] - h;
                let down = loss(&shifted);
                shifted[i] = params[i];
                (up - down) / (2.0 * h)
            })
            .collect()
    }

    /// Each entry must agree to 0.2% relative, plus an absolute slack tied to the largest
    /// gradient so near-zero entries are not judged on f32 rounding alone.
    pub(crate) fn assert_gradients_match(analytic: &[f32], numerical: &[f64]) {
        assert_eq!(analytic.len(), numerical.len());
        let scale = numerical.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        assert!(scale > 1e-3, "gradient is too small to test: {scale}");
        for (i, (&a, &n)) in analytic.iter().zip(numerical).enumerate() {
            let err = (a as f64 - n).abs();
            assert!(
                err <= 2e-3 * n.abs() + 2e-5 * scale,
                "param {i}: analytic {a} vs numerical {n}"
            );
        }
    }

    /// Loss = sum(output ⊙ weights) so dLoss/dOutput = weights.
    fn check_gradient(sizes: &[usize], batch: usize) {
        let net = random_net(sizes, 7);
        let input = random_vec(batch * net.input_size(), 1.5, 8);
        let d_output = random_vec(batch * net.output_size(), 1.0, 9);
        let mut cache = MlpCache::new();
        net.forward(&input, batch, &mut cache);
        let mut grad = vec![0.0; net.n_params()];
        net.backward(&input, &mut cache, &d_output, &mut grad);

        let input64 = to_f64(&input);
        let weights64 = to_f64(&d_output);
        let numerical = numerical_gradient(&to_f64(net.params()), |p| {
            reference_forward(sizes, p, &input64, batch)
                .iter()
                .zip(&weights64)
                .map(|(y, w)| y * w)
                .sum()
        });
        assert_gradients_match(&grad, &numerical);
    }

    #[test]
    fn gradient_of_single_layer_matches_finite_differences() {
        check_gradient(&[4, 3], 5);
    }

    #[test]
    fn gradient_of_three_layer_net_matches_finite_differences() {
        check_gradient(&[5, 7, 6, 3], 4);
    }

    #[test]
    fn backward_accumulates() {
        let net = random_net(&[3, 4, 2], 1);
        let input = random_vec(2 * 3, 1.0, 2);
        let d_output = random_vec(2 * 2, 1.0, 3);
        let mut cache = MlpCache::new();
        net.forward(&input, 2, &mut cache);
        let mut once = vec![0.0; net.n_params()];
        net.backward(&input, &mut cache, &d_output, &mut once);
        let mut twice = once.clone();
        net.backward(&input, &mut cache, &d_output, &mut twice);
        for (a, b) in once.iter().zip(&twice) {
            assert!((2.0 * a - b).abs() <= 1e-6 * a.abs().max(1.0));
        }
    }

    #[test]
    fn forward_matches_f64_reference() {
        let sizes = [6, 16, 9, 4];
        let net = random_net(&sizes, 11);
        let batch = 13;
        let input = random_vec(batch * 6, 2.0, 12);
        let mut cache = MlpCache::new();
        let output = net.forward(&input, batch, &mut cache).to_vec();
        let expected = reference_forward(&sizes, &to_f64(net.params()), &to_f64(&input), batch);
        for (a, e) in output.iter().zip(&expected) {
            assert!((*a as f64 - e).abs() < 1e-5, "{a} vs {e}");
        }
    }

    #[test]
    fn batched_forward_equals_row_by_row() {
        let net = random_net(&[60, 64, 64, 13], 21);
        let batch = 17;
        let input = random_vec(batch * 60, 2.0, 22);
        let mut cache = MlpCache::new();
        let batched = net.forward(&input, batch, &mut cache).to_vec();
        let mut scratch = Vec::new();
        for (row, expected) in input.chunks_exact(60).zip(batched.chunks_exact(13)) {
            let single = net.forward_one(row, &mut scratch);
            for (a, b) in single.iter().zip(expected) {
                assert!((a - b).abs() <= 1e-5, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn cache_reuses_buffers_across_smaller_batches() {
        let net = random_net(&[3, 5, 2], 4);
        let mut cache = MlpCache::new();
        let big = random_vec(8 * 3, 1.0, 5);
        net.forward(&big, 8, &mut cache);
        let pointer = cache.activations[0].as_ptr();
        let small = &big[..2 * 3];
        let out = net.forward(small, 2, &mut cache).to_vec();
        assert_eq!(cache.activations[0].as_ptr(), pointer);
        assert_eq!(cache.batch(), 2);
        let mut scratch = Vec::new();
        assert_eq!(out.len(), 4);
        for (row, expected) in small.chunks_exact(3).zip(out.chunks_exact(2)) {
            let single = net.forward_one(row, &mut scratch);
            assert!(single
                .iter()
                .zip(expected)
                .all(|(a, b)| (a - b).abs() < 1e-6));
        }
    }

    #[test]
    fn same_seed_gives_identical_init_and_other_seed_differs() {
        let sizes = [10, 64, 64, 3];
        let a = Mlp::new(&sizes, 0.01, &mut Pcg64::seed_from_u64(42));
        let b = Mlp::new(&sizes, 0.01, &mut Pcg64::seed_from_u64(42));
        let c = Mlp::new(&sizes, 0.01, &mut Pcg64::seed_from_u64(43));
        assert_eq!(a.params(), b.params());
        assert_ne!(a.params(), c.params());
    }

    #[test]
    fn init_is_orthogonal_with_gains_and_zero_bias() {
        let sizes = [5, 8, 8, 3];
        let net = Mlp::new(&sizes, 0.01, &mut Pcg64::seed_from_u64(3));
        assert_eq!(net.n_params(), 5 * 8 + 8 + 8 * 8 + 8 + 8 * 3 + 3);
        for l in 0..net.n_layers() {
            let (n_in, n_out) = (sizes[l], sizes[l + 1]);
            let gain = if l + 1 == net.n_layers() {
                0.01
            } else {
                2f64.sqrt()
            };
            let (w, b) = net.layer_weight_and_bias(l);
            assert!(b.iter().all(|&v| v == 0.0));
            // The shorter side's vectors are orthonormal (times gain).
            let (count, len) = (n_out.min(n_in), n_out.max(n_in));
            let element = |v: usize, k: usize| {
                let (o, i) = if n_out >= n_in { (k, v) } else { (v, k) };
                w[o * n_in + i] as f64
            };
            for u in 0..count {
                for v in 0..count {
                    let product: f64 = (0..len).map(|k| element(u, k) * element(v, k)).sum();
                    let expected = if u == v { gain * gain } else { 0.0 };
                    assert!(
                        (product - expected).abs() < 1e-5,
                        "layer {l} ({u},{v}): {product}"
                    );
                }
            }
        }
    }

    #[test]
    fn from_params_validates_shapes() {
        assert_eq!(
            Mlp::from_params(&[3], vec![]),
            Err(MlpShapeError::TooFewSizes(vec![3]))
        );
        assert_eq!(
            Mlp::from_params(&[3, 0, 1], vec![]),
            Err(MlpShapeError::ZeroSize(vec![3, 0, 1]))
        );
        assert_eq!(
            Mlp::from_params(&[2, 1], vec![0.0; 2]),
            Err(MlpShapeError::ParamCount {
                sizes: vec![2, 1],
                expected: 3,
                actual: 2
            })
        );
        let net = Mlp::from_params(&[2, 1], vec![1.0, 2.0, 3.0]).unwrap();
        assert_eq!(net.layer_weight_and_bias(0), (&[1.0, 2.0][..], &[3.0][..]));
        assert_eq!((net.input_size(), net.output_size()), (2, 1));
    }
}
