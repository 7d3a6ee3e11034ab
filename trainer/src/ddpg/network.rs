//! A small multilayer perceptron with layer normalisation, its forward and
//! backward passes written out (checked against finite differences in the
//! tests), and every parameter in one flat vector so that Adam, Polyak
//! averaging and copies are plain vector operations.

use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut, DVector};
use rand::{Rng, RngExt};

/// Layer normalisation's ε.
const EPSILON: f64 = 1e-5;

/// One layer; `at` is the offset of its parameters in the flat vector.
#[derive(Clone, Debug, PartialEq)]
enum Layer {
    /// Per sample: `γ ⊙ (x − mean)/√(var + ε) + β`; parameters `γ`, `β`.
    Norm {
        dim: usize,
        at: usize,
    },
    /// `W x + b`; `W` column-major (`outputs × inputs`), then `b`.
    Dense {
        inputs: usize,
        outputs: usize,
        at: usize,
    },
    Relu,
    Tanh,
}

/// What the backward pass needs from the forward pass.
#[derive(Clone, Debug)]
pub struct Cache {
    /// Input of each layer (columns are samples).
    inputs: Vec<DMatrix<f64>>,
    /// For each norm layer: normalised input and `1/√(var + ε)` per sample.
    norms: Vec<Option<(DMatrix<f64>, DVector<f64>)>>,
    /// The network's output.
    pub output: DMatrix<f64>,
}

/// A feed-forward network: `[Norm, Dense, ReLU]` per hidden layer, then
/// `[Norm, Dense]` and an optional `tanh`.
#[derive(Clone, Debug, PartialEq)]
pub struct Network {
    layers: Vec<Layer>,
    /// All parameters.
    pub params: Vec<f64>,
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
        final_scale: f64,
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
                1.0 / (n_in as f64).sqrt()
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
        Self { layers, params }
    }

    /// The weights `W` (`outputs × inputs`, column-major) and biases of the
    /// dense layer whose parameters start at `at`.
    fn dense(&self, at: usize, inputs: usize, outputs: usize) -> (DMatrixView<'_, f64>, &[f64]) {
        let (w, rest) = self.params[at..at + inputs * outputs + outputs].split_at(inputs * outputs);
        (DMatrixView::from_slice(w, outputs, inputs), rest)
    }

    /// Output for inputs `x` (one sample per column).
    pub fn forward(&self, x: &DMatrix<f64>) -> DMatrix<f64> {
        let mut value = x.clone();
        for layer in &self.layers {
            value = self.apply(layer, &value, None);
        }
        value
    }

    /// Output and the cache for [`Network::backward`].
    pub fn forward_cached(&self, x: &DMatrix<f64>) -> Cache {
        let mut inputs = Vec::with_capacity(self.layers.len());
        let mut norms = Vec::with_capacity(self.layers.len());
        let mut value = x.clone();
        for layer in &self.layers {
            let mut norm = None;
            let next = self.apply(layer, &value, Some(&mut norm));
            inputs.push(std::mem::replace(&mut value, next));
            norms.push(norm);
        }
        Cache {
            inputs,
            norms,
            output: value,
        }
    }

    fn apply(
        &self,
        layer: &Layer,
        x: &DMatrix<f64>,
        cache: Option<&mut Option<(DMatrix<f64>, DVector<f64>)>>,
    ) -> DMatrix<f64> {
        match *layer {
            Layer::Norm { dim, at } => {
                // Columns are contiguous in nalgebra's column-major storage, so
                // each sample is one slice and the loops vectorise.
                let gamma = &self.params[at..at + dim];
                let beta = &self.params[at + dim..at + 2 * dim];
                let mut normalised = x.clone();
                let mut inverse_std = DVector::zeros(normalised.ncols());
                let mut y = DMatrix::zeros(dim, normalised.ncols());
                for ((column, out), inv_slot) in normalised
                    .as_mut_slice()
                    .chunks_exact_mut(dim)
                    .zip(y.as_mut_slice().chunks_exact_mut(dim))
                    .zip(inverse_std.iter_mut())
                {
                    let mean = column.iter().sum::<f64>() / dim as f64;
                    let variance =
                        column.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / dim as f64;
                    let inv = 1.0 / (variance + EPSILON).sqrt();
                    *inv_slot = inv;
                    for (((v, o), g), b) in
                        column.iter_mut().zip(out.iter_mut()).zip(gamma).zip(beta)
                    {
                        *v = (*v - mean) * inv;
                        *o = *v * g + b;
                    }
                }
                if let Some(slot) = cache {
                    *slot = Some((normalised, inverse_std));
                }
                y
            }
            Layer::Dense {
                inputs,
                outputs,
                at,
            } => {
                let (w, b) = self.dense(at, inputs, outputs);
                let mut y = w * x;
                for column in y.as_mut_slice().chunks_exact_mut(outputs) {
                    column.iter_mut().zip(b).for_each(|(v, bias)| *v += bias);
                }
                y
            }
            Layer::Relu => x.map(|v| v.max(0.0)),
            Layer::Tanh => x.map(f64::tanh),
        }
    }

    /// Back-propagates `d_output` (∂L/∂output, same shape as the output),
    /// adds ∂L/∂params into `grads` when given, and returns ∂L/∂input.
    pub fn backward(
        &self,
        cache: &Cache,
        d_output: &DMatrix<f64>,
        mut grads: Option<&mut [f64]>,
    ) -> DMatrix<f64> {
        let mut d = d_output.clone();
        for (i, layer) in self.layers.iter().enumerate().rev() {
            let input = &cache.inputs[i];
            d = match *layer {
                Layer::Relu => d.zip_map(input, |g, x| if x > 0.0 { g } else { 0.0 }),
                Layer::Tanh => {
                    let out = if i + 1 < cache.inputs.len() {
                        &cache.inputs[i + 1]
                    } else {
                        &cache.output
                    };
                    d.zip_map(out, |g, y| g * (1.0 - y * y))
                }
                Layer::Dense {
                    inputs,
                    outputs,
                    at,
                } => {
                    let (w, _) = self.dense(at, inputs, outputs);
                    if let Some(grads) = grads.as_deref_mut() {
                        let mut gw = DMatrixViewMut::from_slice(
                            &mut grads[at..at + inputs * outputs],
                            outputs,
                            inputs,
                        );
                        gw.gemm(1.0, &d, &input.transpose(), 1.0);
                        let gb = &mut grads[at + inputs * outputs..at + inputs * outputs + outputs];
                        for column in d.column_iter() {
                            gb.iter_mut().zip(column.iter()).for_each(|(g, v)| *g += v);
                        }
                    }
                    // `transpose() *` reaches matrixmultiply's SIMD kernels; `tr_mul`
                    // runs nalgebra's dot products, measurably slower here.
                    w.transpose() * &d
                }
                Layer::Norm { dim, at } => {
                    let Some((normalised, inverse_std)) = &cache.norms[i] else {
                        unreachable!("forward_cached stores every norm layer's statistics")
                    };
                    let gamma = &self.params[at..at + dim];
                    if let Some(grads) = grads.as_deref_mut() {
                        let (g_gamma, g_beta) = grads[at..at + 2 * dim].split_at_mut(dim);
                        for (dy, x_hat) in d
                            .as_slice()
                            .chunks_exact(dim)
                            .zip(normalised.as_slice().chunks_exact(dim))
                        {
                            for (((gg, gb), g), x) in
                                g_gamma.iter_mut().zip(g_beta.iter_mut()).zip(dy).zip(x_hat)
                            {
                                *gg += g * x;
                                *gb += g;
                            }
                        }
                    }
                    // dx = inv/N · (N·dx̂ − Σdx̂ − x̂·Σ(dx̂ ⊙ x̂)), dx̂ = dy ⊙ γ
                    let n = dim as f64;
                    let mut dx = DMatrix::zeros(dim, d.ncols());
                    let mut d_hat = vec![0.0; dim];
                    for (((out, dy), x_hat), &inv) in dx
                        .as_mut_slice()
                        .chunks_exact_mut(dim)
                        .zip(d.as_slice().chunks_exact(dim))
                        .zip(normalised.as_slice().chunks_exact(dim))
                        .zip(inverse_std.iter())
                    {
                        d_hat
                            .iter_mut()
                            .zip(dy)
                            .zip(gamma)
                            .for_each(|((h, g), w)| *h = g * w);
                        let sum: f64 = d_hat.iter().sum();
                        let dot: f64 = d_hat.iter().zip(x_hat).map(|(h, x)| h * x).sum();
                        for ((o, h), x) in out.iter_mut().zip(&d_hat).zip(x_hat) {
                            *o = inv / n * (n * h - sum - x * dot);
                        }
                    }
                    dx
                }
            };
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    /// L = Σ c ⊙ f(x), a loss whose gradient reaches every output.
    fn loss(net: &Network, x: &DMatrix<f64>, c: &DMatrix<f64>) -> f64 {
        net.forward(x).component_mul(c).sum()
    }

    fn check(net: &Network, x: &DMatrix<f64>) {
        let mut rng = Pcg64Mcg::seed_from_u64(9);
        let out = net.forward(x);
        let c = DMatrix::from_fn(out.nrows(), out.ncols(), |_, _| rng.random_range(-1.0..1.0));
        let cache = net.forward_cached(x);
        let mut grads = vec![0.0; net.params.len()];
        let dx = net.backward(&cache, &c, Some(&mut grads));
        let h = 1e-6;
        for (i, analytic) in grads.iter().enumerate() {
            let (mut plus, mut minus) = (net.clone(), net.clone());
            plus.params[i] += h;
            minus.params[i] -= h;
            let numeric = (loss(&plus, x, &c) - loss(&minus, x, &c)) / (2.0 * h);
            assert!(
                (numeric - analytic).abs() < 1e-6 * (1.0 + numeric.abs()),
                "param {i}: {numeric} vs {analytic}"
            );
        }
        for k in 0..x.len() {
            let (mut plus, mut minus) = (x.clone(), x.clone());
            plus[k] += h;
            minus[k] -= h;
            let numeric = (loss(net, &plus, &c) - loss(net, &minus, &c)) / (2.0 * h);
            assert!(
                (numeric - dx[k]).abs() < 1e-6 * (1.0 + numeric.abs()),
                "input {k}: {numeric} vs {}",
                dx[k]
            );
        }
    }

    fn random_net(tanh: bool) -> (Network, DMatrix<f64>) {
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let mut net = Network::mlp(5, &[4, 3], 2, tanh, 0.5, &mut rng);
        // Move γ and β off their initial 1 and 0 so their gradients matter.
        for p in &mut net.params {
            *p += rng.random_range(-0.3..0.3);
        }
        let x = DMatrix::from_fn(5, 4, |_, _| rng.random_range(-2.0..2.0));
        (net, x)
    }

    #[test]
    fn gradients_match_finite_differences_with_tanh_output() {
        let (net, x) = random_net(true);
        check(&net, &x);
    }

    #[test]
    fn gradients_match_finite_differences_with_linear_output() {
        let (net, x) = random_net(false);
        check(&net, &x);
    }

    #[test]
    fn each_layer_alone_matches_finite_differences() {
        let mut rng = Pcg64Mcg::seed_from_u64(5);
        let x = DMatrix::from_fn(3, 2, |_, _| rng.random_range(-2.0..2.0));
        let norm = Network {
            layers: vec![Layer::Norm { dim: 3, at: 0 }],
            params: vec![1.2, 0.7, -0.4, 0.1, -0.2, 0.3],
        };
        check(&norm, &x);
        let dense = Network {
            layers: vec![Layer::Dense {
                inputs: 3,
                outputs: 2,
                at: 0,
            }],
            params: (0..8).map(|_| rng.random_range(-1.0..1.0)).collect(),
        };
        check(&dense, &x);
        let relu = Network {
            layers: vec![Layer::Relu],
            params: vec![],
        };
        check(&relu, &x.map(|v| if v.abs() < 0.01 { 0.5 } else { v }));
        let tanh = Network {
            layers: vec![Layer::Tanh],
            params: vec![],
        };
        check(&tanh, &x);
    }
}
