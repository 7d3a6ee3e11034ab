//! A small multilayer perceptron with layer normalisation, its forward and
//! backward passes written out (checked against finite differences in the
//! tests), and every parameter in one flat vector so that Adam, Polyak
//! averaging and copies are plain vector operations.

use super::kernels::{self, GradientScratch, NormStatistics, Start, Strided};
use rand::{Rng, RngExt};

/// Layer normalisation's ε.
const EPSILON: f32 = 1e-5;

/// One layer; `at` is the offset of its parameters in the flat vector.
#[derive(Clone, Debug, PartialEq)]
enum Layer {
    /// Per sample: `γ ⊙ (x − mean)/√(var + ε) + β`; parameters `γ`, `β`.
    Norm {
        dim: usize,
        at: usize,
    },
    /// `W x + b`; `W` row-major (`outputs × inputs`), then `b`.
    Dense {
        inputs: usize,
        outputs: usize,
        at: usize,
    },
    Relu,
    Tanh,
}

/// A minibatch's pass through a network: the input of each layer, the norm
/// layers' statistics, the output and the gradients flowing back, stored
/// one feature per row with the samples contiguous (`x[i·n + j]`). Made once
/// per network and batch size ([`Network::cache`]) and reused by every pass,
/// so that an update allocates nothing.
#[derive(Clone, Debug)]
pub struct Cache {
    /// Samples.
    n: usize,
    /// Input of each layer; then the network's output.
    values: Vec<Vec<f32>>,
    /// For each norm layer, its statistics (empty for the others).
    norms: Vec<NormStatistics>,
    /// Two gradient buffers the backward pass alternates between.
    gradients: [Vec<f32>; 2],
    /// The dense layers' parameter gradients' scratch.
    scratch: GradientScratch,
}

impl Cache {
    /// The input of the next pass (`inputs × n`), to be written.
    pub fn input_mut(&mut self) -> &mut [f32] {
        self.values
            .first_mut()
            .map_or(&mut [], |v| v.as_mut_slice())
    }

    /// The output of the last forward pass (`outputs × n`).
    pub fn output(&self) -> &[f32] {
        self.values.last().map_or(&[], |v| v.as_slice())
    }
}

/// A feed-forward network: `[Norm, Dense, ReLU]` per hidden layer, then
/// `[Norm, Dense]` and an optional `tanh`.
#[derive(Clone, Debug, PartialEq)]
pub struct Network {
    layers: Vec<Layer>,
    /// Width of each layer's input, then of the output.
    widths: Vec<usize>,
    /// All parameters.
    pub params: Vec<f32>,
}

impl Network {
    /// Layer normalisation before each dense layer, ReLU between them.
    /// Dense weights start uniform in `±1/√fan_in` (biases 0), the last
    /// layer's in `±final_scale`; norms start at `γ = 1, β = 0`.
    pub fn mlp(
        inputs: usize,
        hidden: &[usize],
        outputs: usize,
        tanh: bool,
        final_scale: f32,
        rng: &mut impl Rng,
    ) -> Self {
        let mut layers = Vec::new();
        let mut params = Vec::new();
        let sizes: Vec<usize> = std::iter::once(inputs)
            .chain(hidden.iter().copied())
            .chain([outputs])
            .collect();
        for (i, pair) in sizes.windows(2).enumerate() {
            let (n_in, n_out) = (pair[0], pair[1]);
            layers.push(Layer::Norm {
                dim: n_in,
                at: params.len(),
            });
            params.extend(std::iter::repeat_n(1.0, n_in));
            params.extend(std::iter::repeat_n(0.0, n_in));
            let last = i + 2 == sizes.len();
            let bound = if last {
                final_scale
            } else {
                1.0 / (n_in as f32).sqrt()
            };
            layers.push(Layer::Dense {
                inputs: n_in,
                outputs: n_out,
                at: params.len(),
            });
            params.extend((0..n_in * n_out).map(|_| rng.random_range(-bound..bound)));
            params.extend(std::iter::repeat_n(0.0, n_out));
            if !last {
                layers.push(Layer::Relu);
            }
        }
        if tanh {
            layers.push(Layer::Tanh);
        }
        Self::of_layers(layers, inputs, params)
    }

    fn of_layers(layers: Vec<Layer>, inputs: usize, params: Vec<f32>) -> Self {
        let mut widths = vec![inputs];
        let mut width = inputs;
        for layer in &layers {
            if let Layer::Dense { outputs, .. } = *layer {
                width = outputs;
            }
            widths.push(width);
        }
        Self {
            layers,
            widths,
            params,
        }
    }

    /// Buffers for passes of `n` samples.
    pub fn cache(&self, n: usize) -> Cache {
        let widest = self.widths.iter().copied().max().unwrap_or(0);
        Cache {
            n,
            values: self.widths.iter().map(|w| vec![0.0; w * n]).collect(),
            norms: self
                .layers
                .iter()
                .map(|layer| match *layer {
                    Layer::Norm { dim, .. } => NormStatistics::new(dim, n),
                    _ => NormStatistics::default(),
                })
                .collect(),
            gradients: [vec![0.0; widest * n], vec![0.0; widest * n]],
            scratch: GradientScratch::new(widest, n),
        }
    }

    /// Output for inputs `x` (`inputs × n`, samples contiguous).
    pub fn forward(&self, x: &[f32], n: usize) -> Vec<f32> {
        let mut cache = self.cache(n);
        cache.input_mut().copy_from_slice(x);
        self.forward_cached(&mut cache);
        cache.output().to_vec()
    }

    /// Runs the input in `cache` ([`Cache::input_mut`]) through the
    /// network, keeping what [`Network::backward`] needs.
    pub fn forward_cached(&self, cache: &mut Cache) {
        let n = cache.n;
        for (i, layer) in self.layers.iter().enumerate() {
            let (done, rest) = cache.values.split_at_mut(i + 1);
            let (x, y) = (&done[i], &mut rest[0]);
            match *layer {
                Layer::Norm { dim, at } => {
                    let (gamma, beta) = self.params[at..at + 2 * dim].split_at(dim);
                    kernels::norm_forward(x, (gamma, beta), EPSILON, &mut cache.norms[i], y, n);
                }
                Layer::Dense {
                    inputs,
                    outputs,
                    at,
                } => {
                    let (w, b) = self.dense(at, inputs, outputs);
                    let weights = Strided {
                        values: w,
                        row_step: inputs,
                        column_step: 1,
                    };
                    kernels::product(weights, (outputs, inputs), x, Start::Bias(b), y, n);
                }
                Layer::Relu => kernels::zip_apply(y, x, |_, v| v.max(0.0)),
                Layer::Tanh => {
                    y.iter_mut().zip(x).for_each(|(o, v)| *o = v.tanh());
                }
            }
        }
    }

    /// The weights `W` (`outputs × inputs`, row-major) and biases of the
    /// dense layer whose parameters start at `at`.
    fn dense(&self, at: usize, inputs: usize, outputs: usize) -> (&[f32], &[f32]) {
        self.params[at..at + inputs * outputs + outputs].split_at(inputs * outputs)
    }

    /// Back-propagates `d_output` (∂L/∂output, `outputs × n`) through the
    /// pass in `cache`, adds ∂L/∂params into `grads` when given, and
    /// returns ∂L/∂input (`inputs × n`).
    pub fn backward<'c>(
        &self,
        cache: &'c mut Cache,
        d_output: &[f32],
        mut grads: Option<&mut [f32]>,
    ) -> &'c [f32] {
        let n = cache.n;
        let [current, next] = &mut cache.gradients;
        let (mut d, mut spare) = (current, next);
        d[..d_output.len()].copy_from_slice(d_output);
        for (i, layer) in self.layers.iter().enumerate().rev() {
            let input = &cache.values[i];
            let (in_len, out_len) = (self.widths[i] * n, self.widths[i + 1] * n);
            match *layer {
                Layer::Relu => {
                    kernels::zip_apply(
                        &mut d[..out_len],
                        input,
                        |g, x| if x > 0.0 { g } else { 0.0 },
                    );
                }
                Layer::Tanh => {
                    let out = &cache.values[i + 1];
                    kernels::zip_apply(&mut d[..out_len], out, |g, y| g * (1.0 - y * y));
                }
                Layer::Dense {
                    inputs,
                    outputs,
                    at,
                } => {
                    let (w, _) = self.dense(at, inputs, outputs);
                    if let Some(grads) = grads.as_deref_mut() {
                        let (gw, gb) = grads[at..at + inputs * outputs + outputs]
                            .split_at_mut(inputs * outputs);
                        kernels::dense_gradients(
                            &d[..out_len],
                            input,
                            (inputs, outputs),
                            (gw, gb),
                            &mut cache.scratch,
                            n,
                        );
                    }
                    let transposed = Strided {
                        values: w,
                        row_step: 1,
                        column_step: inputs,
                    };
                    kernels::product(
                        transposed,
                        (inputs, outputs),
                        &d[..out_len],
                        Start::Zero,
                        &mut spare[..in_len],
                        n,
                    );
                    std::mem::swap(&mut d, &mut spare);
                }
                Layer::Norm { dim, at } => {
                    let gamma = &self.params[at..at + dim];
                    let norm_grads = grads
                        .as_deref_mut()
                        .map(|g| g[at..at + 2 * dim].split_at_mut(dim));
                    kernels::norm_backward(
                        &d[..out_len],
                        gamma,
                        &cache.norms[i],
                        norm_grads,
                        &mut spare[..in_len],
                        n,
                    );
                    std::mem::swap(&mut d, &mut spare);
                }
            }
        }
        &d[..self.widths[0] * n]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    /// L = Σ c ⊙ f(x), a loss whose gradient reaches every output.
    fn loss(net: &Network, x: &[f32], n: usize, c: &[f32]) -> f64 {
        net.forward(x, n)
            .iter()
            .zip(c)
            .map(|(&y, &c)| f64::from(y) * f64::from(c))
            .sum()
    }

    fn check(net: &Network, x: &[f32], n: usize) {
        let mut rng = Pcg64Mcg::seed_from_u64(9);
        let out = net.forward(x, n);
        let c: Vec<f32> = out.iter().map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut cache = net.cache(n);
        cache.input_mut().copy_from_slice(x);
        net.forward_cached(&mut cache);
        assert_eq!(cache.output(), out.as_slice());
        let mut grads = vec![0.0; net.params.len()];
        let dx = net.backward(&mut cache, &c, Some(&mut grads)).to_vec();
        // A step large against f32's rounding of the loss and small enough
        // that no kink of a ReLU falls within it at these inputs.
        let h = 1e-3;
        for (i, analytic) in grads.iter().enumerate() {
            let (mut plus, mut minus) = (net.clone(), net.clone());
            plus.params[i] += h;
            minus.params[i] -= h;
            let numeric = (loss(&plus, x, n, &c) - loss(&minus, x, n, &c)) / f64::from(2.0 * h);
            assert!(
                (numeric - f64::from(*analytic)).abs() < 2e-3 * (1.0 + numeric.abs()),
                "param {i}: {numeric} vs {analytic}"
            );
        }
        for k in 0..x.len() {
            let (mut plus, mut minus) = (x.to_vec(), x.to_vec());
            plus[k] += h;
            minus[k] -= h;
            let numeric = (loss(net, &plus, n, &c) - loss(net, &minus, n, &c)) / f64::from(2.0 * h);
            assert!(
                (numeric - f64::from(dx[k])).abs() < 2e-3 * (1.0 + numeric.abs()),
                "input {k}: {numeric} vs {}",
                dx[k]
            );
        }
    }

    /// A network and inputs of `n` samples (on and off the kernels' lanes).
    fn random_net(tanh: bool, n: usize) -> (Network, Vec<f32>) {
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let mut net = Network::mlp(5, &[4, 3], 2, tanh, 0.5, &mut rng);
        // Move γ and β off their initial 1 and 0 so their gradients matter.
        for p in &mut net.params {
            *p += rng.random_range(-0.3..0.3);
        }
        let x = (0..5 * n).map(|_| rng.random_range(-2.0..2.0)).collect();
        (net, x)
    }

    #[test]
    fn gradients_match_finite_differences_with_tanh_output() {
        for n in [4, 11] {
            let (net, x) = random_net(true, n);
            check(&net, &x, n);
        }
    }

    #[test]
    fn gradients_match_finite_differences_with_linear_output() {
        for n in [4, 11] {
            let (net, x) = random_net(false, n);
            check(&net, &x, n);
        }
    }

    #[test]
    fn each_layer_alone_matches_finite_differences() {
        let mut rng = Pcg64Mcg::seed_from_u64(5);
        let n = 2;
        let x: Vec<f32> = (0..3 * n).map(|_| rng.random_range(-2.0..2.0)).collect();
        let norm = Network::of_layers(
            vec![Layer::Norm { dim: 3, at: 0 }],
            3,
            vec![1.2, 0.7, -0.4, 0.1, -0.2, 0.3],
        );
        check(&norm, &x, n);
        let dense = Network::of_layers(
            vec![Layer::Dense {
                inputs: 3,
                outputs: 2,
                at: 0,
            }],
            3,
            (0..8).map(|_| rng.random_range(-1.0..1.0)).collect(),
        );
        check(&dense, &x, n);
        let relu = Network::of_layers(vec![Layer::Relu], 3, vec![]);
        let away_from_the_kink: Vec<f32> = x
            .iter()
            .map(|&v| if v.abs() < 0.01 { 0.5 } else { v })
            .collect();
        check(&relu, &away_from_the_kink, n);
        let tanh = Network::of_layers(vec![Layer::Tanh], 3, vec![]);
        check(&tanh, &x, n);
    }

    #[test]
    fn a_pass_does_not_depend_on_the_other_samples_of_its_batch() {
        // Samples side by side in the kernels' lanes, or alone in their
        // tail: the same bits (what lets `act` run one sample).
        let (net, x) = random_net(true, 11);
        let batch = net.forward(&x, 11);
        for j in 0..11 {
            let alone: Vec<f32> = (0..5).map(|i| x[i * 11 + j]).collect();
            let out = net.forward(&alone, 1);
            assert_eq!(out, [batch[j], batch[11 + j]], "sample {j}");
        }
    }
}
