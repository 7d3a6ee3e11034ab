//! Plant models fitted to a record of `u` and `y`: FOPDT, SOPDT (real
//! lags), SOPDT with a zero (an inverse response or a lead), an
//! oscillating second order and integrating (with lag), dead time included
//! and fractional, by least squares on the simulated response (the
//! output-error method). They are the process models of the usual
//! identification toolboxes (MATLAB's `P1D`, `P2D`, `P2DZ`, `P2DU`, `P1DI`).
//!
//! For a candidate model the record's input drives the model's exact
//! sampled response ([`PlantModel::discretize`], so a fractional dead time
//! is exact and the cost is smooth in it); the gain and the output's rest
//! level enter linearly and are solved for in closed form, and Nelder–Mead
//! searches the time constants and the dead time on a logarithmic scale
//! (the zero's signed time on an `asinh` one) from a two-point start and a
//! small grid.

use crate::PlantModel;
use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{DMatrix, DVector};
use std::fmt;

/// A record of a process at rest at its first sample: evenly spaced
/// samples of the input and the output, in deviation from that rest.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// Sample time `Δt` (s).
    pub sample_time: f64,
    /// Input change from rest per sample.
    pub u: Vec<f64>,
    /// Output change from rest per sample.
    pub y: Vec<f64>,
}

/// A closed-loop episode from rest is a record of its plant: the
/// controller's output `u` and the measurement `y` (the identification
/// of a plant from its baseline episode).
impl From<&crate::Episode> for Record {
    fn from(episode: &crate::Episode) -> Self {
        Self {
            sample_time: episode.sample_time,
            u: episode.u.iter().map(|&v| f64::from(v)).collect(),
            y: episode.y.iter().map(|&v| f64::from(v)).collect(),
        }
    }
}

/// The structure of a fitted model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Structure {
    /// `K e^(−θs)/(τs + 1)`.
    Fopdt,
    /// `K e^(−θs)/((τ1 s + 1)(τ2 s + 1))`.
    Sopdt,
    /// `K e^(−θs)/(s(τs + 1))`.
    Integrating,
    /// `K e^(−θs)/(s²/ω² + 2ζs/ω + 1)` with `ζ < 1`: a response that
    /// overshoots and rings, which no lag model follows (the loop file's
    /// `kind = "sopdt"` with `omega` and `zeta`).
    Oscillatory,
    /// `K (βs + 1) e^(−θs)/((τ1 s + 1)(τ2 s + 1))`, `β` of either sign: a
    /// step response that first moves the wrong way (`β < 0`, a
    /// right-half-plane zero) or overshoots without ringing (`β > τ`).
    /// Dead time alone stands in for an inverse response at low frequency
    /// only: a zero's gain keeps rising where a delay's stays flat, and
    /// gains tuned on the SOPDT of such a plant measured `Ms` 2.41 on it
    /// under a bound of 2 (docs/BENCHMARKS.md, "Mismatch"). The loop file's
    /// `kind = "tf"`.
    SopdtZero,
}

/// The least damping the oscillatory fit searches: below it a step
/// response rings for hundreds of periods, beyond what a step test logs.
pub const MIN_DAMPING: f64 = 0.02;

impl Structure {
    /// Every structure, in the order they are reported.
    pub const ALL: [Self; 5] = [
        Self::Fopdt,
        Self::Sopdt,
        Self::Integrating,
        Self::Oscillatory,
        Self::SopdtZero,
    ];

    /// The structures a tuner's prior is fitted from (the baseline
    /// episode: `DDPG default`'s pretraining, safe-bo's prior mean, the
    /// identified shield): every one but [`Structure::SopdtZero`]. The
    /// tuners' figures (docs/TUNERS.md, `pidtune suite`) were measured with
    /// these four; the zero's fit would change the prior on every plant
    /// with an inverse response, which those benchmarks have not measured.
    pub const PRIOR: [Self; 4] = [
        Self::Fopdt,
        Self::Sopdt,
        Self::Integrating,
        Self::Oscillatory,
    ];

    /// `fopdt`, `sopdt`, `integrating`, `oscillatory`, `sopdt-zero`: what
    /// `identify` calls the fit (`--model`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Fopdt => "fopdt",
            Self::Sopdt => "sopdt",
            Self::Integrating => "integrating",
            Self::Oscillatory => "oscillatory",
            Self::SopdtZero => "sopdt-zero",
        }
    }

    /// The structure `identify` calls `name` ([`Structure::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The loop file's `kind` of the fit's model (`sopdt` for the
    /// oscillatory one, written with `omega` and `zeta`; `tf` for the one
    /// with a zero).
    pub fn kind(self) -> &'static str {
        match self {
            Self::Oscillatory => "sopdt",
            Self::SopdtZero => "tf",
            other => other.name(),
        }
    }

    /// Number of fitted parameters, the gain included.
    pub fn parameters(self) -> usize {
        match self {
            Self::Fopdt | Self::Integrating => 3,
            Self::Sopdt | Self::Oscillatory => 4,
            Self::SopdtZero => 5,
        }
    }

    /// Whether shape parameter `index` (the dead time last) is the zero's
    /// signed time `β`, searched as `asinh(β/Δt)` (linear near 0,
    /// logarithmic in `|β|` beyond a sample): every other one is positive
    /// and searched as its logarithm.
    fn is_zero(self, index: usize) -> bool {
        self == Self::SopdtZero && index == 2
    }

    /// The search coordinate of shape parameter `index` of value `value`.
    fn to_search(self, index: usize, value: f64, record: &Record) -> f64 {
        if self.is_zero(index) {
            (value / record.sample_time).asinh()
        } else {
            value.ln()
        }
    }

    /// Shape parameter `index` at search coordinate `v`, within its bounds.
    fn at_search(self, index: usize, v: f64, record: &Record) -> f64 {
        let (lo, hi) = self.log_bounds(index, record);
        if self.is_zero(index) {
            v.clamp(lo, hi).sinh() * record.sample_time
        } else {
            v.clamp(lo, hi).exp()
        }
    }

    /// The model of gain `gain` and the searched parameters `p` (the
    /// shape parameters, then the dead time).
    fn model(self, gain: f64, p: &[f64]) -> Option<PlantModel> {
        match (self, p) {
            (Self::Fopdt, &[tau, theta]) => PlantModel::fopdt(gain, tau, theta).ok(),
            (Self::Sopdt, &[t1, t2, theta]) => PlantModel::sopdt(gain, t1, t2, theta).ok(),
            (Self::Integrating, &[lag, theta]) => PlantModel::integrating(gain, lag, theta).ok(),
            (Self::Oscillatory, &[period, zeta, theta]) => {
                PlantModel::oscillatory(gain, 1.0 / period, zeta, theta).ok()
            }
            (Self::SopdtZero, &[t1, t2, beta, theta]) => {
                PlantModel::rational(&[gain * beta, gain], &[t1 * t2, t1 + t2, 1.0], theta).ok()
            }
            _ => None,
        }
    }

    /// The search's bounds on the coordinate of shape parameter `index`
    /// (the dead time last): the logarithms of `[Δt/100, 10 × the record's
    /// span]` for a time, of `[MIN_DAMPING, 1]` for the damping, and
    /// `±asinh(10 × span/Δt)` for the zero's `β`.
    fn log_bounds(self, index: usize, record: &Record) -> (f64, f64) {
        if self == Self::Oscillatory && index == 1 {
            return (MIN_DAMPING.ln(), 0.0);
        }
        let span = record.sample_time * record.u.len() as f64;
        if self.is_zero(index) {
            let reach = (10.0 * span / record.sample_time).asinh();
            return (-reach, reach);
        }
        ((record.sample_time / 100.0).ln(), (10.0 * span).ln())
    }
}

/// One fitted model.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    /// Its structure.
    pub structure: Structure,
    /// Gain `K` (the velocity gain for the integrating model).
    pub gain: f64,
    /// The shape parameters: time constants (s) `[τ]`, `[τ1, τ2]` (the
    /// larger first) or `[lag]`; for [`Structure::Oscillatory`] `[1/ω, ζ]`
    /// (1/ω in s); for [`Structure::SopdtZero`] `[τ1, τ2, β]` (s).
    pub time_constants: Vec<f64>,
    /// Dead time `θ` (s).
    pub dead_time: f64,
    /// The output's rest level, relative to the record's first sample.
    pub offset: f64,
    /// `‖y − ŷ‖ / ‖y − ȳ‖`: 0 for a perfect fit, 1 for no better than the
    /// mean.
    pub nrmse: f64,
    /// Akaike's criterion `N ln(SSR/N) + 2p`, by which the best is chosen.
    pub aic: f64,
    /// Relative standard errors of `[K, time constants…, θ]` from the
    /// Gauss–Newton covariance `σ²(JᵀJ)⁻¹`, widened by `N / N_eff` for
    /// residuals that are correlated (quantisation, drift, a model that
    /// does not fit: each sample then tells less than an independent one
    /// would): the confidence of each.
    pub relative_std_errors: Vec<f64>,
    /// Whether each of `[K, time constants…, θ]` ended on its search
    /// bound (`[Δt/100, 10 × the record's span]`): the record does not
    /// tell its value, only that it is beyond what the search tried.
    pub at_bound: Vec<bool>,
    /// `N_eff`: the residuals' sample count deflated by their
    /// autocorrelation, `N / (1 + 2 Σ ρ_k)` over the lags of positive
    /// correlation (at most [`MAX_LAGS`]).
    pub effective_samples: f64,
    /// The covariance of `[K, time constants…, θ]` whose diagonal gives
    /// [`Fit::relative_std_errors`]; `None` where it could not be formed.
    pub covariance: Option<DMatrix<f64>>,
    /// The model's response to the record's input, offset included.
    pub response: Vec<f64>,
}

/// Relative standard error above which a parameter counts as not
/// identified by the record.
pub const MAX_RELATIVE_ERROR: f64 = 0.5;

/// Lags of the residuals' autocorrelation summed for `N_eff`.
pub const MAX_LAGS: usize = 2000;

impl Fit {
    /// The names of `[K, time constants…, θ]` as the loop file spells them
    /// for this structure.
    pub fn parameter_names(&self) -> &'static [&'static str] {
        match self.structure {
            Structure::Fopdt => &["gain", "time_constant", "dead_time"],
            Structure::Sopdt => &[
                "gain",
                "time_constants[0]",
                "time_constants[1]",
                "dead_time",
            ],
            Structure::Integrating => &["gain", "lag", "dead_time"],
            Structure::Oscillatory => &["gain", "1/omega", "zeta", "dead_time"],
            Structure::SopdtZero => &[
                "gain",
                "time_constants[0]",
                "time_constants[1]",
                "zero",
                "dead_time",
            ],
        }
    }

    /// The parameters the record does not identify: on a search bound, or
    /// with a relative standard error above [`MAX_RELATIVE_ERROR`] (or not
    /// finite), by name.
    pub fn unidentified(&self) -> Vec<&'static str> {
        self.parameter_names()
            .iter()
            .zip(&self.relative_std_errors)
            .zip(&self.at_bound)
            .filter(|((_, e), b)| **b || !e.is_finite() || **e > MAX_RELATIVE_ERROR)
            .map(|((name, _), _)| *name)
            .collect()
    }

    /// The fitted model.
    ///
    /// # Errors
    /// None for a fit this module made (its parameters are valid).
    pub fn model(&self) -> Result<PlantModel, crate::ModelError> {
        let mut p = self.time_constants.clone();
        p.push(self.dead_time);
        self.structure
            .model(self.gain, &p)
            .ok_or(crate::ModelError::NonFinite("fitted parameter"))
    }
}

/// A record that cannot be fitted.
#[derive(Clone, Debug, PartialEq)]
pub enum IdentifyError {
    /// Fewer samples than the fit needs.
    TooShort {
        /// Samples given.
        samples: usize,
    },
    /// The input never changes: nothing excites the plant.
    ConstantInput,
    /// The output never changes.
    ConstantOutput,
    /// No structure could be fitted.
    NoFit,
}

impl fmt::Display for IdentifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TooShort { samples } => write!(
                f,
                "{samples} samples are too few to fit a model: give at least {MIN_SAMPLES}"
            ),
            Self::ConstantInput => f.write_str(
                "u never changes: there is no step or other input that excites the plant",
            ),
            Self::ConstantOutput => f.write_str("y never changes: the record shows no response"),
            Self::NoFit => f.write_str("no model structure could be fitted to the record"),
        }
    }
}

impl std::error::Error for IdentifyError {}

/// Fewest samples [`identify`] takes.
pub const MIN_SAMPLES: usize = 10;

/// The output of `model` from rest for the input `u` held over samples of
/// `sample_time`, by its exact sampled response in f64; `None` when the
/// model cannot be discretised or the response overflows.
///
/// ```
/// let m = sim::PlantModel::fopdt(2.0, 5.0, 1.0)?;
/// let y = sim::identify::response(&m, 1.0, &[1.0; 50]).unwrap();
/// assert_eq!(y[1], 0.0); // one sample of dead time
/// assert!((y[49] - 2.0).abs() < 1e-3);
/// # Ok::<(), sim::ModelError>(())
/// ```
pub fn response(model: &PlantModel, sample_time: f64, u: &[f64]) -> Option<Vec<f64>> {
    let discrete = model.discretize(sample_time).ok()?;
    let (a, b, c) = (discrete.a(), discrete.b(), discrete.c());
    let delay = discrete.delay();
    let mut x = DVector::<f64>::zeros(b.len());
    let mut next = x.clone();
    let mut y = Vec::with_capacity(u.len());
    for n in 0..u.len() {
        y.push(c.dot(&x));
        let input = n.checked_sub(delay).map_or(0.0, |k| u[k]);
        // x ← A·x + b·input in place: the same operations as
        // `a * &x + b * input` (so the same bits), without its three
        // allocations per sample, which were most of a fit's time.
        a.mul_to(&x, &mut next);
        next.axpy(input, b, 1.0);
        std::mem::swap(&mut x, &mut next);
    }
    y.iter().all(|v| v.is_finite()).then_some(y)
}

fn respond(model: &PlantModel, record: &Record) -> Option<Vec<f64>> {
    response(model, record.sample_time, &record.u)
}

/// The least-squares gain and output offset for `p` (the response is
/// linear in both: `y ≈ K·m + c`), and the residual sum of squares. The
/// offset absorbs the noise of the rest level the record is measured from.
fn solve(structure: Structure, p: &[f64], record: &Record) -> Option<(f64, f64, f64, Vec<f64>)> {
    let unit = respond(&structure.model(1.0, p)?, record)?;
    let n = unit.len() as f64;
    let (sm, sy) = (unit.iter().sum::<f64>(), record.y.iter().sum::<f64>());
    let (smm, smy) = unit
        .iter()
        .zip(&record.y)
        .fold((0.0, 0.0), |(mm, my), (m, y)| (mm + m * m, my + m * y));
    let det = n * smm - sm * sm;
    if det <= f64::EPSILON * n * smm {
        return None;
    }
    let gain = (n * smy - sm * sy) / det;
    let offset = (sy - gain * sm) / n;
    let response: Vec<f64> = unit.iter().map(|m| gain * m + offset).collect();
    let ssr = response
        .iter()
        .zip(&record.y)
        .map(|(m, y)| (y - m).powi(2))
        .sum();
    Some((gain, offset, ssr, response))
}

struct Problem<'a> {
    structure: Structure,
    record: &'a Record,
}

/// Parameters from the search's coordinates, each within its bounds
/// ([`Structure::log_bounds`]).
fn parameters(structure: Structure, log: &[f64], record: &Record) -> Vec<f64> {
    log.iter()
        .enumerate()
        .map(|(i, &v)| structure.at_search(i, v, record))
        .collect()
}

/// Whether searched parameter `index` ended within 1 % of a search bound.
/// The oscillatory fit's damping at 1 is not on a bound that hides a
/// value: it says the response does not ring, which the SOPDT's real lags
/// then describe.
fn on_bound(structure: Structure, index: usize, value: f64, record: &Record) -> bool {
    let (lo, hi) = structure.log_bounds(index, record);
    let v = structure.to_search(index, value, record);
    v - lo < 0.01 || (hi - v < 0.01 && !(structure == Structure::Oscillatory && index == 1))
}

/// `N / (1 + 2 Σ ρ_k)` of `residuals`, summing the autocorrelations `ρ_k`
/// from lag 1 until the first that is not positive (or [`MAX_LAGS`]);
/// within `[1, N]`. White residuals give about `N`; AR(1) residuals of
/// coefficient `φ` about `N (1 − φ)/(1 + φ)`.
pub fn effective_samples(residuals: &[f64]) -> f64 {
    let n = residuals.len();
    if n < 2 {
        return n as f64;
    }
    let mean = residuals.iter().sum::<f64>() / n as f64;
    let centred: Vec<f64> = residuals.iter().map(|r| r - mean).collect();
    let c0: f64 = centred.iter().map(|r| r * r).sum();
    if c0 <= 0.0 {
        return n as f64;
    }
    let mut sum = 0.0;
    for k in 1..(n / 4).min(MAX_LAGS) {
        let rho = centred[k..]
            .iter()
            .zip(&centred)
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / c0;
        if rho <= 0.0 {
            break;
        }
        sum += rho;
    }
    (n as f64 / (1.0 + 2.0 * sum)).clamp(1.0, n as f64)
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, log: &Self::Param) -> Result<f64, Error> {
        let p = parameters(self.structure, log, self.record);
        Ok(solve(self.structure, &p, self.record).map_or(f64::INFINITY, |(_, _, ssr, _)| ssr))
    }
}

/// Start values: the two-point method on the step-like response — `t28`,
/// `t63` where `y` first passes 28.3 % and 63.2 % of its final change,
/// `τ = 1.5 (t63 − t28)`, `θ = t63 − τ` (for the integrating model the lag
/// a tenth of the record and `θ` where `y` leaves 5 % of its span) — and a
/// small grid over the record's time scales, for inputs that are no single
/// step. An SOPDT starts with unequal lags: the cost is symmetric in them.
fn starts(structure: Structure, record: &Record) -> Vec<Vec<f64>> {
    let dt = record.sample_time;
    let span = dt * record.y.len() as f64;
    let last = record.y.last().copied().unwrap_or(0.0);
    let first_past = |fraction: f64| {
        record
            .y
            .iter()
            .position(|&v| v.abs() >= fraction * last.abs())
            .map_or(span / 2.0, |n| n as f64 * dt)
    };
    let (t28, t63) = (first_past(0.283), first_past(0.632));
    let floor = |v: f64| v.max(dt / 10.0);
    let tau = floor(1.5 * (t63 - t28));
    let theta = floor(t63 - tau);
    let two_point = match structure {
        Structure::Fopdt => vec![tau, theta],
        Structure::Sopdt => vec![floor(tau / 1.5), floor(tau / 4.0), theta],
        Structure::Integrating => vec![floor(span / 10.0), floor(first_past(0.05))],
        // A lightly damped second order passes 63 % at about 1/ω.
        Structure::Oscillatory => vec![floor(t63 - first_past(0.05)), 0.3, floor(first_past(0.05))],
        // An inverse response delays the 28 % and 63 % points as a dead
        // time would: the lags as the SOPDT's, the zero of either sign.
        Structure::SopdtZero => vec![floor(tau / 1.5), floor(tau / 4.0), -tau / 4.0, theta],
    };
    let mut all = vec![two_point.clone()];
    if structure == Structure::SopdtZero {
        let mut lead = two_point;
        lead[2] = -lead[2];
        all.push(lead);
    }
    for scale in [span / 50.0, span / 15.0, span / 5.0] {
        for theta in [dt, span / 30.0] {
            match structure {
                Structure::Fopdt | Structure::Integrating => all.push(vec![scale, theta]),
                Structure::Sopdt => {
                    for ratio in [0.2, 0.5] {
                        all.push(vec![scale, floor(ratio * scale), theta]);
                    }
                }
                Structure::Oscillatory => {
                    for zeta in [0.1, 0.5] {
                        all.push(vec![scale / 3.0, zeta, theta]);
                    }
                }
                Structure::SopdtZero => {
                    for beta in [-0.5 * scale, 0.5 * scale] {
                        all.push(vec![scale, floor(0.5 * scale), beta, theta]);
                    }
                }
            }
        }
    }
    all
}

/// Fits `structure` to `record`, searching from [`starts`] and from
/// `extra` (shape parameters, the dead time last).
fn fit(structure: Structure, record: &Record, extra: &[Vec<f64>]) -> Option<Fit> {
    let mut best: Option<(f64, Vec<f64>)> = None;
    for start in starts(structure, record)
        .into_iter()
        .chain(extra.iter().cloned())
    {
        let origin: Vec<f64> = start
            .iter()
            .enumerate()
            .map(|(i, &v)| structure.to_search(i, v, record))
            .collect();
        let mut simplex = vec![origin.clone()];
        for i in 0..origin.len() {
            let mut vertex = origin.clone();
            vertex[i] += 0.7;
            simplex.push(vertex);
        }
        let Ok(solver) = NelderMead::new(simplex).with_sd_tolerance(1e-12) else {
            continue;
        };
        let problem = Problem { structure, record };
        let Ok(result) = Executor::new(problem, solver)
            .configure(|state| state.max_iters(600))
            .run()
        else {
            continue;
        };
        if let Some(p) = result.state.best_param.clone() {
            let cost = result.state.best_cost;
            if best.as_ref().is_none_or(|(c, _)| cost < *c) {
                best = Some((cost, p));
            }
        }
    }
    let (_, log) = best?;
    let mut p = parameters(structure, &log, record);
    let (gain, offset, ssr, response) = solve(structure, &p, record)?;
    if matches!(structure, Structure::Sopdt | Structure::SopdtZero) && p[1] > p[0] {
        p.swap(0, 1);
    }
    let n = record.y.len() as f64;
    let mean = record.y.iter().sum::<f64>() / n;
    let spread: f64 = record.y.iter().map(|y| (y - mean).powi(2)).sum();
    let dead_time = p.pop()?;
    let mut all = vec![gain];
    all.extend(&p);
    all.push(dead_time);
    let mut at_bound = vec![false];
    at_bound.extend(
        all[1..]
            .iter()
            .enumerate()
            .map(|(i, &v)| on_bound(structure, i, v, record)),
    );
    let residuals: Vec<f64> = record.y.iter().zip(&response).map(|(y, m)| y - m).collect();
    let effective = effective_samples(&residuals);
    let covariance = covariance(structure, &all, ssr, record, effective);
    Some(Fit {
        structure,
        gain,
        time_constants: p,
        dead_time,
        offset,
        nrmse: (ssr / spread).sqrt(),
        // Fits closer than 0.1 % of the output's spread count as equal, so
        // that rounding does not pick the larger model on clean data.
        aic: n * (ssr.max(1e-6 * spread) / n).ln() + 2.0 * structure.parameters() as f64,
        relative_std_errors: std_errors(&all, covariance.as_ref()),
        covariance,
        at_bound,
        effective_samples: effective,
        response,
    })
}

/// The covariance `σ² (JᵀJ)⁻¹ · N/N_eff` of `[K, …, θ]` (the rest level's
/// row and column dropped), from a central-difference Jacobian of the
/// response; `None` when the Jacobian is singular or a response fails.
fn covariance(
    structure: Structure,
    all: &[f64],
    ssr: f64,
    record: &Record,
    effective: f64,
) -> Option<DMatrix<f64>> {
    let n = record.y.len();
    let k = all.len();
    let respond_at =
        |q: &[f64]| -> Option<Vec<f64>> { respond(&structure.model(q[0], &q[1..])?, record) };
    // The output's rest level is fitted too (a column of ones): leaving it
    // out takes the gain as known as the step's end alone would make it,
    // which measured a quarter of its spread over noise seeds.
    let mut jacobian = DMatrix::<f64>::from_element(n, k + 1, 1.0);
    for j in 0..k {
        let h = 1e-6 * all[j].abs().max(record.sample_time * 1e-3);
        let (mut up, mut down) = (all.to_vec(), all.to_vec());
        up[j] += h;
        // The gain and the zero take either sign; the times stay ≥ 0.
        down[j] = if j == 0 || structure.is_zero(j - 1) {
            down[j] - h
        } else {
            (down[j] - h).max(0.0)
        };
        let (a, b) = (respond_at(&up)?, respond_at(&down)?);
        let step = up[j] - down[j];
        for i in 0..n {
            jacobian[(i, j)] = (a[i] - b[i]) / step;
        }
    }
    // Correlated residuals carry less information than as many
    // independent ones: the covariance grows by N/N_eff.
    let sigma2 = ssr / (n.saturating_sub(k + 1).max(1)) as f64 * (n as f64 / effective.max(1.0));
    let inverse = (jacobian.transpose() * &jacobian).try_inverse()?;
    let covariance = inverse.view((0, 0), (k, k)) * sigma2;
    covariance
        .iter()
        .all(|v| v.is_finite())
        .then_some(covariance)
}

/// The relative standard errors on `covariance`'s diagonal.
fn std_errors(all: &[f64], covariance: Option<&DMatrix<f64>>) -> Vec<f64> {
    match covariance {
        Some(c) => (0..all.len())
            .map(|j| c[(j, j)].max(0.0).sqrt() / all[j].abs().max(f64::MIN_POSITIVE))
            .collect(),
        None => vec![f64::INFINITY; all.len()],
    }
}

impl Fit {
    /// The parameter vectors `[K, time constants…, θ]` at `±distance`
    /// standard deviations along each principal axis of the fit's
    /// confidence region (the eigenvectors of its covariance), lags and
    /// dead time kept above `Δt/100`: the plants the record cannot tell
    /// from this one, as far apart as the region reaches — where a box of
    /// each parameter's error would put corners that correlated
    /// parameters (an SOPDT's second lag and its dead time) never reach
    /// together. Empty without a covariance.
    pub fn principal_points(&self, distance: f64, sample_time: f64) -> Vec<Vec<f64>> {
        let Some(c) = &self.covariance else {
            return Vec::new();
        };
        let mut centre = vec![self.gain];
        centre.extend(&self.time_constants);
        centre.push(self.dead_time);
        let eigen = c.clone().symmetric_eigen();
        let mut points = Vec::new();
        for (axis, &value) in eigen.eigenvalues.iter().enumerate() {
            let spread = value.max(0.0).sqrt() * distance;
            for sign in [-1.0, 1.0] {
                let point: Vec<f64> = centre
                    .iter()
                    .enumerate()
                    .map(|(i, &p)| {
                        let v = p + sign * spread * eigen.eigenvectors[(i, axis)];
                        if i == 0 || self.structure.is_zero(i - 1) {
                            v
                        } else if self.structure == Structure::Oscillatory && i == 2 {
                            v.max(MIN_DAMPING)
                        } else {
                            v.max(sample_time / 100.0)
                        }
                    })
                    .collect();
                points.push(point);
            }
        }
        points
    }
}

/// Every structure fitted to `record`, best (least AIC) first.
///
/// ```
/// use sim::{PlantModel, identify::{Record, Structure, identify}};
/// // The step response of 2 e^(−3.2s)/(10s + 1), sampled at 0.5 s.
/// let dt = 0.5;
/// let y: Vec<f64> = (0..200).map(|n| {
///     let t = n as f64 * dt - 3.2;
///     if t > 0.0 { 2.0 * (1.0 - (-t / 10.0).exp()) } else { 0.0 }
/// }).collect();
/// let record = Record { sample_time: dt, u: vec![1.0; 200], y };
/// let fits = identify(&record)?;
/// let best = &fits[0];
/// assert!((best.gain - 2.0).abs() < 0.02 && (best.dead_time - 3.2).abs() < 0.03);
/// # Ok::<(), sim::identify::IdentifyError>(())
/// ```
///
/// # Errors
/// [`IdentifyError`]: too few samples, a constant input or output, or no
/// structure fits.
pub fn identify(record: &Record) -> Result<Vec<Fit>, IdentifyError> {
    identify_among(record, &Structure::ALL)
}

/// [`identify`] with the structures `among` only (e.g.
/// [`Structure::PRIOR`]), best (least AIC) first.
///
/// # Errors
/// As [`identify`]; [`IdentifyError::NoFit`] when `among` is empty.
pub fn identify_among(record: &Record, among: &[Structure]) -> Result<Vec<Fit>, IdentifyError> {
    if record.y.len() < MIN_SAMPLES || record.u.len() != record.y.len() {
        return Err(IdentifyError::TooShort {
            samples: record.y.len().min(record.u.len()),
        });
    }
    if record.u.iter().all(|&u| u == 0.0) {
        return Err(IdentifyError::ConstantInput);
    }
    if record.y.iter().all(|&y| y == record.y[0]) {
        return Err(IdentifyError::ConstantOutput);
    }
    let mut fits: Vec<Fit> = among
        .iter()
        .filter(|&&s| s != Structure::SopdtZero)
        .filter_map(|&s| fit(s, record, &[]))
        .collect();
    // The zero's fit also starts from the SOPDT's, with a small zero of
    // each sign: a plant without one then fits at least as well as the
    // SOPDT, and only a zero that pays for its parameter (AIC) wins.
    if among.contains(&Structure::SopdtZero) {
        let from_sopdt: Vec<Vec<f64>> = fits
            .iter()
            .filter(|f| f.structure == Structure::Sopdt)
            .flat_map(|f| {
                let (t1, t2, theta) = (f.time_constants[0], f.time_constants[1], f.dead_time);
                [-0.1, 0.1].map(|r| vec![t1, t2, r * t1, theta])
            })
            .collect();
        fits.extend(fit(Structure::SopdtZero, record, &from_sopdt));
    }
    if fits.is_empty() {
        return Err(IdentifyError::NoFit);
    }
    fits.sort_by(|a, b| a.aic.total_cmp(&b.aic));
    Ok(fits)
}
