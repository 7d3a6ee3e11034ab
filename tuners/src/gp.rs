//! A Gaussian process on the unit cube: Matérn-5/2 kernel with one length
//! scale per input, a constant mean estimated in closed form, observation
//! noise, and hyperparameters fitted by maximum a posteriori (marginal
//! likelihood under log-normal priors) with Nelder–Mead.
//!
//! Written here rather than taken from `friedrich` (the maintained Rust GP
//! crate on nalgebra): its kernels have one length scale for all inputs,
//! and on the surface the tuner learns that predicts measurably worse; it
//! also brings a second nalgebra version. The comparison (fit time,
//! prediction time, held-out error) is `cargo bench -p tuners --bench gp`,
//! its figures in docs/BENCHMARKS.md ("Gaussian process").

use argmin::core::{CostFunction, Error as ArgminError, Executor};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{Cholesky, DMatrix, DVector, Dyn};

/// Bounds and log-normal priors of the hyperparameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Priors {
    /// Median and bounds of each length scale (unit-cube units).
    pub lengthscale: Prior,
    /// Of the signal's standard deviation (the targets' units).
    pub signal: Prior,
    /// Of the observation noise's standard deviation.
    pub noise: Prior,
    /// Standard deviation of the zero-mean normal prior on the constant
    /// mean: few observations leave it near 0, many estimate it freely.
    pub mean_std: f64,
}

/// A log-normal prior on a positive hyperparameter, truncated to bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prior {
    /// Its median.
    pub median: f64,
    /// Standard deviation of its logarithm.
    pub log_std: f64,
    /// Least value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Prior {
    fn log_density(&self, log_value: f64) -> f64 {
        let z = (log_value - self.median.ln()) / self.log_std;
        -0.5 * z * z
    }

    fn clamp(&self, log_value: f64) -> f64 {
        log_value.clamp(self.min.ln(), self.max.ln())
    }
}

/// Hyperparameters: one length scale per input, the signal and the noise
/// standard deviations.
#[derive(Clone, Debug, PartialEq)]
pub struct Hyperparameters {
    /// Length scale per input.
    pub lengthscales: Vec<f64>,
    /// Signal standard deviation `σ_f`.
    pub signal: f64,
    /// Observation-noise standard deviation `σ_n`.
    pub noise: f64,
}

impl Hyperparameters {
    /// Each at its prior's median, for `dims` inputs.
    pub fn medians(priors: &Priors, dims: usize) -> Self {
        Self {
            lengthscales: vec![priors.lengthscale.median; dims],
            signal: priors.signal.median,
            noise: priors.noise.median,
        }
    }

    fn to_log(&self) -> Vec<f64> {
        self.lengthscales
            .iter()
            .chain([&self.signal, &self.noise])
            .map(|v| v.ln())
            .collect()
    }

    /// From logarithms, each clamped to its prior's bounds.
    fn from_log(log: &[f64], priors: &Priors) -> Self {
        let dims = log.len().saturating_sub(2);
        let at = |i: usize| log.get(i).copied().unwrap_or(0.0);
        Self {
            lengthscales: (0..dims)
                .map(|i| priors.lengthscale.clamp(at(i)).exp())
                .collect(),
            signal: priors.signal.clamp(at(dims)).exp(),
            noise: priors.noise.clamp(at(dims + 1)).exp(),
        }
    }

    fn log_prior(&self, priors: &Priors) -> f64 {
        self.lengthscales
            .iter()
            .map(|l| priors.lengthscale.log_density(l.ln()))
            .sum::<f64>()
            + priors.signal.log_density(self.signal.ln())
            + priors.noise.log_density(self.noise.ln())
    }
}

/// Matérn-5/2 correlation at scaled distance `r`.
fn matern52(r: f64) -> f64 {
    let s = 5f64.sqrt() * r;
    (1.0 + s + s * s / 3.0) * (-s).exp()
}

/// A Gaussian process conditioned on its observations.
#[derive(Clone, Debug)]
pub struct GaussianProcess {
    inputs: Vec<Vec<f64>>,
    hyper: Hyperparameters,
    cholesky: Cholesky<f64, Dyn>,
    /// `K⁻¹ (y − m)`.
    weights: DVector<f64>,
    /// The constant mean: its posterior mode under its normal prior
    /// (generalised least squares when that prior is flat).
    mean: f64,
    log_likelihood: f64,
}

impl GaussianProcess {
    /// Conditions on `inputs` (points of equal dimension) and `targets`
    /// with fixed hyperparameters and a constant mean of prior standard
    /// deviation `mean_std` (infinite: estimated freely); `None` for no points, mismatched
    /// lengths, non-finite values or a covariance that is not positive
    /// definite.
    ///
    /// ```
    /// use tuners::gp::{GaussianProcess, Hyperparameters};
    /// let hyper = Hyperparameters { lengthscales: vec![0.3], signal: 1.0, noise: 1e-3 };
    /// let gp = GaussianProcess::fit(vec![vec![0.2], vec![0.8]], &[1.0, -1.0], hyper, f64::INFINITY).unwrap();
    /// let (mean, std) = gp.predict(&[0.2]);
    /// assert!((mean - 1.0).abs() < 1e-3 && std < 0.01);
    /// ```
    pub fn fit(
        inputs: Vec<Vec<f64>>,
        targets: &[f64],
        hyper: Hyperparameters,
        mean_std: f64,
    ) -> Option<Self> {
        let n = inputs.len();
        let dims = hyper.lengthscales.len();
        if n == 0
            || targets.len() != n
            || inputs.iter().any(|x| x.len() != dims)
            || !targets
                .iter()
                .chain(inputs.iter().flatten())
                .all(|v| v.is_finite())
        {
            return None;
        }
        let kernel = |a: &[f64], b: &[f64]| covariance(&hyper, a, b);
        let noise = hyper.noise * hyper.noise;
        let k = DMatrix::from_fn(n, n, |i, j| {
            kernel(&inputs[i], &inputs[j]) + if i == j { noise } else { 0.0 }
        });
        let cholesky = k.cholesky()?;
        let y = DVector::from_column_slice(targets);
        let ones = DVector::from_element(n, 1.0);
        let k_inv_ones = cholesky.solve(&ones);
        let k_inv_y = cholesky.solve(&y);
        // The posterior mode of the mean under its normal prior.
        let mean = ones.dot(&k_inv_y) / (ones.dot(&k_inv_ones) + (mean_std * mean_std).recip());
        let weights = &k_inv_y - &k_inv_ones * mean;
        let centred = y.add_scalar(-mean);
        let log_det: f64 = cholesky.l_dirty().diagonal().iter().map(|d| d.ln()).sum();
        let log_likelihood = -0.5 * centred.dot(&weights)
            - log_det
            - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
        log_likelihood.is_finite().then_some(Self {
            inputs,
            hyper,
            cholesky,
            weights,
            mean,
            log_likelihood,
        })
    }

    /// Conditions on the observations with the hyperparameters of highest
    /// posterior density, searched from `start`; `None` as for
    /// [`GaussianProcess::fit`].
    ///
    /// ```
    /// use tuners::gp::{GaussianProcess, Hyperparameters, Prior, Priors};
    /// let priors = Priors {
    ///     lengthscale: Prior { median: 0.3, log_std: 1.0, min: 0.01, max: 10.0 },
    ///     signal: Prior { median: 1.0, log_std: 1.0, min: 1e-3, max: 10.0 },
    ///     noise: Prior { median: 0.01, log_std: 2.0, min: 1e-4, max: 1.0 },
    ///     mean_std: f64::INFINITY,
    /// };
    /// let xs: Vec<Vec<f64>> = (0..12).map(|i| vec![i as f64 / 11.0]).collect();
    /// let ys: Vec<f64> = xs.iter().map(|x| (6.0 * x[0]).sin()).collect();
    /// let gp = GaussianProcess::optimise(xs, &ys, &priors, Hyperparameters::medians(&priors, 1), 200).unwrap();
    /// let (mean, _) = gp.predict(&[0.5]);
    /// assert!((mean - 3f64.sin()).abs() < 0.02);
    /// ```
    pub fn optimise(
        inputs: Vec<Vec<f64>>,
        targets: &[f64],
        priors: &Priors,
        start: Hyperparameters,
        max_iterations: u64,
    ) -> Option<Self> {
        let fallback = Self::fit(inputs.clone(), targets, start.clone(), priors.mean_std)?;
        let x0 = start.to_log();
        // A simplex of half a log unit along each hyperparameter.
        let mut simplex = vec![x0.clone()];
        for i in 0..x0.len() {
            let mut vertex = x0.clone();
            vertex[i] += 0.5;
            simplex.push(vertex);
        }
        let problem = Posterior {
            inputs: &inputs,
            targets,
            priors,
        };
        let best = NelderMead::new(simplex)
            .with_sd_tolerance(1e-6)
            .ok()
            .and_then(|solver| {
                Executor::new(problem, solver)
                    .configure(|state| state.max_iters(max_iterations))
                    .run()
                    .ok()
            })
            .and_then(|result| result.state.best_param)
            .map(|log: Vec<f64>| Hyperparameters::from_log(&log, priors));
        let fitted = best.and_then(|hyper| Self::fit(inputs, targets, hyper, priors.mean_std));
        let score = |gp: &Self| gp.log_likelihood + gp.hyper.log_prior(priors);
        Some(match fitted {
            Some(gp) if score(&gp) >= score(&fallback) => gp,
            _ => fallback,
        })
    }

    /// Posterior mean and standard deviation of the latent function at `x`
    /// (observation noise excluded).
    pub fn predict(&self, x: &[f64]) -> (f64, f64) {
        let k = DVector::from_iterator(
            self.inputs.len(),
            self.inputs.iter().map(|xi| covariance(&self.hyper, xi, x)),
        );
        let mean = self.mean + k.dot(&self.weights);
        let v = self
            .cholesky
            .l_dirty()
            .solve_lower_triangular(&k)
            .unwrap_or_else(|| DVector::zeros(k.len()));
        let variance = self.hyper.signal * self.hyper.signal - v.norm_squared();
        (mean, variance.max(0.0).sqrt())
    }

    /// [`GaussianProcess::predict`] at each of `points`, as one triangular
    /// solve.
    pub fn predict_many(&self, points: &[Vec<f64>]) -> Vec<(f64, f64)> {
        let n = self.inputs.len();
        let k = DMatrix::from_fn(n, points.len(), |i, j| {
            covariance(&self.hyper, &self.inputs[i], &points[j])
        });
        let means = k.tr_mul(&self.weights);
        let v = self
            .cholesky
            .l_dirty()
            .solve_lower_triangular(&k)
            .unwrap_or_else(|| DMatrix::zeros(n, points.len()));
        let signal = self.hyper.signal * self.hyper.signal;
        (0..points.len())
            .map(|j| {
                let variance = signal - v.column(j).norm_squared();
                (self.mean + means[j], variance.max(0.0).sqrt())
            })
            .collect()
    }

    /// The hyperparameters in force.
    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hyper
    }
}

fn covariance(hyper: &Hyperparameters, a: &[f64], b: &[f64]) -> f64 {
    let r2: f64 = a
        .iter()
        .zip(b)
        .zip(&hyper.lengthscales)
        .map(|((x, y), l)| ((x - y) / l).powi(2))
        .sum();
    hyper.signal * hyper.signal * matern52(r2.sqrt())
}

/// The negative log posterior density of the hyperparameters' logarithms.
struct Posterior<'a> {
    inputs: &'a [Vec<f64>],
    targets: &'a [f64],
    priors: &'a Priors,
}

impl CostFunction for Posterior<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, log: &Self::Param) -> Result<f64, ArgminError> {
        let hyper = Hyperparameters::from_log(log, self.priors);
        // Outside the bounds the clamped point's density, lowered by the
        // distance, so that the simplex turns back.
        let outside: f64 = log
            .iter()
            .zip(hyper.to_log())
            .map(|(a, b)| (a - b).abs())
            .sum();
        let score = GaussianProcess::fit(
            self.inputs.to_vec(),
            self.targets,
            hyper.clone(),
            self.priors.mean_std,
        )
        .map_or(f64::INFINITY, |gp| {
            -(gp.log_likelihood + hyper.log_prior(self.priors))
        });
        Ok(score + 10.0 * outside)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn priors() -> Priors {
        Priors {
            lengthscale: Prior {
                median: 0.3,
                log_std: 1.0,
                min: 0.01,
                max: 10.0,
            },
            signal: Prior {
                median: 1.0,
                log_std: 1.0,
                min: 1e-3,
                max: 10.0,
            },
            noise: Prior {
                median: 0.01,
                log_std: 2.0,
                min: 1e-4,
                max: 1.0,
            },
            mean_std: f64::INFINITY,
        }
    }

    #[test]
    fn predictions_agree_one_by_one_and_in_bulk() {
        let xs: Vec<Vec<f64>> = (0..9)
            .map(|i| vec![i as f64 / 8.0, (i * i % 7) as f64 / 7.0])
            .collect();
        let ys: Vec<f64> = xs.iter().map(|x| x[0] * x[0] - x[1]).collect();
        let hyper = Hyperparameters {
            lengthscales: vec![0.4, 0.6],
            signal: 0.7,
            noise: 1e-3,
        };
        let gp = GaussianProcess::fit(xs, &ys, hyper, f64::INFINITY).unwrap();
        let points = vec![vec![0.1, 0.9], vec![0.5, 0.5], vec![2.0, -1.0]];
        for (p, bulk) in points.iter().zip(gp.predict_many(&points)) {
            let one = gp.predict(p);
            assert!((one.0 - bulk.0).abs() < 1e-12 && (one.1 - bulk.1).abs() < 1e-12);
        }
        // Far from the data: the mean, and the prior's uncertainty.
        let (_, far) = gp.predict(&[50.0, 50.0]);
        assert!((far - 0.7).abs() < 1e-9);
    }

    #[test]
    fn noise_is_learnt_from_the_scatter() {
        // y = sin(6x) plus a deterministic scatter of standard deviation 0.1.
        let xs: Vec<Vec<f64>> = (0..60).map(|i| vec![i as f64 / 59.0]).collect();
        let scatter = |i: usize| 0.1 * 3f64.sqrt() * (((i * 7919) % 101) as f64 / 50.0 - 1.0);
        let ys: Vec<f64> = xs
            .iter()
            .enumerate()
            .map(|(i, x)| (6.0 * x[0]).sin() + scatter(i))
            .collect();
        let p = priors();
        let gp =
            GaussianProcess::optimise(xs.clone(), &ys, &p, Hyperparameters::medians(&p, 1), 300)
                .unwrap();
        let noise = gp.hyperparameters().noise;
        assert!((0.06..0.16).contains(&noise), "learnt noise {noise}");
        let clean_ys: Vec<f64> = xs.iter().map(|x| (6.0 * x[0]).sin()).collect();
        let clean =
            GaussianProcess::optimise(xs, &clean_ys, &p, Hyperparameters::medians(&p, 1), 300)
                .unwrap();
        assert!(clean.hyperparameters().noise < 0.01);
    }

    #[test]
    fn bad_data_is_refused() {
        let h = Hyperparameters::medians(&priors(), 1);
        let inf = f64::INFINITY;
        assert!(GaussianProcess::fit(vec![], &[], h.clone(), inf).is_none());
        assert!(GaussianProcess::fit(vec![vec![0.0]], &[f64::NAN], h.clone(), inf).is_none());
        assert!(GaussianProcess::fit(vec![vec![0.0, 1.0]], &[1.0], h, inf).is_none());
    }
}
