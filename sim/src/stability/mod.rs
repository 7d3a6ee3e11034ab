//! Stability of a PID loop on the discretised plant: the paper's heuristic
//! and the exact linear criterion (SEMANTICS §7).
//!
//! Without saturation the loop is linear. With `r = 0` the law of SEMANTICS §3 is
//! `U = −C(z) Y`, `C(z) = Kp + Ki·z/(z−1) + Kd·(z−1)/z`, and the plant is
//! `Y = z^(−d) B(z)/A(z) U`. The closed loop's characteristic polynomial
//!
//! `z(z−1)·z^d·A(z) + B(z)·[Kp z(z−1) + Ki z² + Kd (z−1)²]`
//!
//! has degree `n + d + 2`: one root per state of the loop (plant, delay
//! line, integral, previous measurement). Its roots are the eigenvalues of
//! the closed-loop matrix, so the spectral radius is their largest modulus.
//! With `τI = 0` the integral state is constant and unobservable: the common
//! factor `(z−1)` is cancelled rather than reported as a marginal mode.

mod map;
mod margins;

pub use map::{GridSpec, MapSummary, PointResult, StabilityMap};
pub use margins::{Margins, NOISE_GRID, Robustness};

/// The worst case of one gain set over a model set
/// ([`ClosedLoop::worst_case`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorstCase {
    /// Models checked, the nominal included.
    pub models: usize,
    /// The largest spectral radius.
    pub spectral_radius: f64,
    /// The largest `Ms`.
    pub max_sensitivity: f64,
    /// The least gain margin (dB), of the loops that have one.
    pub gain_margin_db: Option<f64>,
    /// The least phase margin (degrees), of the loops that have one.
    pub phase_margin_deg: Option<f64>,
    /// The loop of the largest `Ms` (or unstable): 0 the nominal, `k`
    /// member `k − 1`.
    pub worst_model: usize,
}

use crate::DiscreteModel;
use nalgebra::DMatrix;
use pid_core::Gains;

/// The paper's rule, for any loop: unstable when the episode's cost exceeds
/// `threshold` (the loop's `R_bmk`; the paper's 15) **and** the output
/// overshoots the setpoint (`peak`, the peak of `y` in the step's direction,
/// passes `|setpoint|`).
///
/// ```
/// assert!(sim::stability::heuristic_unstable(20.0, 8.0, 7.5, 15.0));
/// assert!(!sim::stability::heuristic_unstable(20.0, 7.0, 7.5, 15.0)); // sluggish, not unstable
/// assert!(!sim::stability::heuristic_unstable(20.0, 8.0, 7.5, 25.0));
/// ```
pub fn heuristic_unstable(mse: f32, peak: f32, setpoint: f32, threshold: f32) -> bool {
    mse > threshold && peak > setpoint.abs()
}

/// The closed loop around a plant, with the parts of its characteristic
/// polynomial that do not depend on the gains computed once.
///
/// The polynomial is linear in `(Kp, Ki, Kd)`:
/// `z^d A(z)·z(z−1) + Kp·B(z) z(z−1) + Ki·B(z) z² + Kd·B(z)(z−1)²`, so a
/// grid point costs three scaled additions and a Schur–Cohn test, with no
/// allocation beyond two scratch vectors.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedLoop {
    /// `z^d A(z)·z(z−1)` and the three gain terms, ascending powers of `z`.
    base: Vec<f64>,
    proportional: Vec<f64>,
    integral: Vec<f64>,
    derivative: Vec<f64>,
    /// The same four with `(z−1)` cancelled, for `Ki = 0`.
    base_no_integral: Vec<f64>,
    proportional_no_integral: Vec<f64>,
    derivative_no_integral: Vec<f64>,
    /// The plant's pulse transfer `B(z)/(z^d A(z))`, ascending powers.
    plant_num: Vec<f64>,
    plant_den: Vec<f64>,
    sample_time: f64,
    /// The derivative filter's pole `τf/(τf+Δt)` (0: no filter).
    filter_pole: f64,
    /// The margins' fine and coarse frequency grids, with the plant's
    /// response on them: built on first use, shared by the clones.
    grids: margins::Grids,
    /// The loops around the other plants of the model set (docs/LOOP.md):
    /// the robustness constraint holds on every one ([`Robustness::excess`]);
    /// the spectral radius and margins of this loop stay the nominal
    /// model's. Empty without a set.
    members: std::sync::Arc<[ClosedLoop]>,
}

impl ClosedLoop {
    /// The loop around `plant` with the plain law (no derivative filter).
    pub fn new(plant: &DiscreteModel) -> Self {
        Self::with_derivative_filter(plant, 0.0)
    }

    /// The loop around `plant` with a derivative filter of time constant
    /// `time_constant` seconds (SEMANTICS §3): its pole
    /// `p = τf/(τf+Δt)` puts `(z − p)` where the plain law has `z` in the
    /// derivative's denominator, `D(z) = −Kd·(1−p)·(z−1)/(z−p)·Y(z)`, so the
    /// loop's order is the same and the polynomial is still linear in the
    /// gains: `z^d A(z)(z−1)(z−p) + Kp·B(z)(z−1)(z−p) + Ki·B(z) z(z−p) +
    /// Kd(1−p)·B(z)(z−1)²`. A negative or non-finite time constant is no
    /// filter.
    ///
    /// ```
    /// use sim::{PlantModel, stability::ClosedLoop};
    /// let plant = PlantModel::paper().discretize(1.0)?;
    /// let gains = pid_core::Gains::new(1.0, 10.0, 5.0)?;
    /// let (plain, filtered) = (ClosedLoop::new(&plant), ClosedLoop::with_derivative_filter(&plant, 2.0));
    /// // The filter's lag costs robustness (GM 5.2 → 4.3, Ms 1.25 → 1.31),
    /// // and it cuts the derivative's noise (7.8 → 2.8).
    /// let (m0, m1) = (plain.margins(gains), filtered.margins(gains));
    /// assert!(m1.gain_margin < m0.gain_margin && m1.max_sensitivity > m0.max_sensitivity);
    /// assert!(filtered.noise_gain(gains) < 0.5 * plain.noise_gain(gains));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn with_derivative_filter(plant: &DiscreteModel, time_constant: f64) -> Self {
        let dt = plant.sample_time();
        let p = if time_constant.is_finite() && time_constant > 0.0 {
            time_constant / (time_constant + dt)
        } else {
            0.0
        };
        let (num, den) = plant.pulse_transfer();
        let mut delayed_den = vec![0.0; plant.delay()];
        delayed_den.extend_from_slice(&den);
        let degree = delayed_den.len() + 1;
        let padded = |mut p: Vec<f64>, len: usize| {
            p.resize(len, 0.0);
            p
        };
        Self {
            // (z − 1)(z − p) = z² − (1 + p)z + p; z(z − p) = z² − pz.
            base: padded(multiply(&delayed_den, &[p, -(1.0 + p), 1.0]), degree + 1),
            proportional: padded(multiply(&num, &[p, -(1.0 + p), 1.0]), degree + 1),
            integral: padded(multiply(&num, &[0.0, -p, 1.0]), degree + 1),
            derivative: padded(multiply(&num, &[1.0, -2.0, 1.0]), degree + 1),
            base_no_integral: padded(multiply(&delayed_den, &[-p, 1.0]), degree),
            proportional_no_integral: padded(multiply(&num, &[-p, 1.0]), degree),
            derivative_no_integral: padded(multiply(&num, &[-1.0, 1.0]), degree),
            grids: margins::Grids::default(),
            plant_num: num,
            plant_den: delayed_den,
            sample_time: dt,
            filter_pole: p,
            members: std::sync::Arc::from([]),
        }
    }

    /// This loop with the loops around the other plants of its model set.
    pub fn with_members(mut self, members: std::sync::Arc<[ClosedLoop]>) -> Self {
        self.members = members;
        self
    }

    /// The largest spectral radius of `gains` over this loop and its
    /// members (NaN, a degenerate polynomial, counts as unstable: ∞).
    pub fn worst_spectral_radius(&self, gains: Gains) -> f64 {
        std::iter::once(self)
            .chain(self.members.iter())
            .map(|lp| {
                let rho = lp.spectral_radius(gains);
                if rho.is_nan() { f64::INFINITY } else { rho }
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The loops around the model set's other plants.
    pub fn members(&self) -> &[ClosedLoop] {
        &self.members
    }

    /// The worst case of `gains` over this loop and its members: the
    /// largest spectral radius and `Ms`, the least gain and phase margins,
    /// and which loop has the largest `Ms` (0: this one, `k`: member
    /// `k − 1`; a loop unstable there counts as the worst).
    pub fn worst_case(&self, gains: Gains) -> WorstCase {
        let mut worst = WorstCase {
            models: 1 + self.members.len(),
            spectral_radius: f64::NEG_INFINITY,
            max_sensitivity: f64::NEG_INFINITY,
            gain_margin_db: None,
            phase_margin_deg: None,
            worst_model: 0,
        };
        let mut worst_key = f64::NEG_INFINITY;
        for (k, lp) in std::iter::once(self).chain(self.members.iter()).enumerate() {
            let rho = lp.spectral_radius(gains);
            let m = lp.margins(gains);
            worst.spectral_radius = worst.spectral_radius.max(rho);
            worst.max_sensitivity = worst.max_sensitivity.max(m.max_sensitivity);
            let least = |a: Option<f64>, b: Option<f64>| match (a, b) {
                (Some(x), Some(y)) => Some(x.min(y)),
                (x, y) => x.or(y),
            };
            worst.gain_margin_db = least(worst.gain_margin_db, m.gain_margin_db());
            worst.phase_margin_deg = least(worst.phase_margin_deg, m.phase_margin_deg);
            // Unstable beats any Ms; NaN counts as unstable.
            let key = if rho.is_nan() || rho >= 1.0 {
                f64::INFINITY
            } else {
                m.max_sensitivity
            };
            if key > worst_key {
                worst_key = key;
                worst.worst_model = k;
            }
        }
        worst
    }

    /// The characteristic polynomial with `gains`, ascending powers of `z`.
    pub fn characteristic_polynomial(&self, gains: Gains) -> Vec<f64> {
        let mut out = Vec::new();
        self.characteristic_into(gains, &mut out);
        out
    }

    /// The derivative filter's pole `τf/(τf+Δt)` (0 without a filter).
    pub fn filter_pole(&self) -> f64 {
        self.filter_pole
    }

    /// `(Kp, Ki, Kd)` of the law at this sample time (SEMANTICS §3), `Kd`
    /// the weight of the measurement's change, `(1 − p)·Kp·τD/Δt`.
    fn coefficients(&self, gains: Gains) -> (f64, f64, f64) {
        let dt = self.sample_time;
        let kp = f64::from(gains.kp());
        let kd = (1.0 - self.filter_pole) * kp * f64::from(gains.td()) / dt;
        let ki = if gains.ti() == 0.0 {
            0.0
        } else {
            kp * dt / f64::from(gains.ti())
        };
        (kp, ki, kd)
    }

    fn characteristic_into(&self, gains: Gains, out: &mut Vec<f64>) {
        let (kp, ki, kd) = self.coefficients(gains);
        out.clear();
        // Ki = 0 also when Kp = 0: the integral state is then constant.
        if ki == 0.0 {
            out.extend(
                self.base_no_integral
                    .iter()
                    .zip(&self.proportional_no_integral)
                    .zip(&self.derivative_no_integral)
                    .map(|((b, p), d)| b + kp * p + kd * d),
            );
        } else {
            out.extend(
                self.base
                    .iter()
                    .zip(&self.proportional)
                    .zip(&self.integral)
                    .zip(&self.derivative)
                    .map(|(((b, p), i), d)| b + kp * p + ki * i + kd * d),
            );
        }
    }

    /// Exact criterion: unstable when the spectral radius is ≥ 1.
    ///
    /// ```
    /// use sim::{PlantModel, stability::ClosedLoop};
    /// let lp = ClosedLoop::new(&PlantModel::paper().discretize(1.0)?);
    /// assert!(!lp.is_unstable(sim::paper_baseline()));
    /// assert!(lp.is_unstable(pid_core::Gains::new(10.0, 1.0, 0.0)?));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn is_unstable(&self, gains: Gains) -> bool {
        let mut scratch = Scratch::default();
        self.is_unstable_with(gains, &mut scratch)
    }

    /// [`ClosedLoop::is_unstable`] reusing `scratch` (no allocation after
    /// the first call).
    pub fn is_unstable_with(&self, gains: Gains, scratch: &mut Scratch) -> bool {
        self.characteristic_into(gains, &mut scratch.poly);
        !schur_stable_in_place(&mut scratch.poly, &mut scratch.next)
    }

    /// Whether the spectral radius with `gains` is below `radius`: the
    /// Schur–Cohn test ([`is_schur_stable`]) on the characteristic
    /// polynomial with `z` scaled by `radius`, `O(n²)` where
    /// [`ClosedLoop::spectral_radius`]'s eigenvalues are `O(n³)` (a dead
    /// time of 30 samples is a polynomial of degree ~35). Not below for a
    /// radius that is not positive and finite, or a degenerate polynomial.
    ///
    /// ```
    /// use sim::{PlantModel, stability::ClosedLoop};
    /// let lp = ClosedLoop::new(&PlantModel::paper().discretize(1.0)?);
    /// let gains = sim::paper_baseline();
    /// let rho = lp.spectral_radius(gains);
    /// assert!(lp.spectral_radius_below(gains, rho + 1e-6));
    /// assert!(!lp.spectral_radius_below(gains, rho - 1e-6));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn spectral_radius_below(&self, gains: Gains, radius: f64) -> bool {
        if !(radius > 0.0 && radius.is_finite()) {
            return false;
        }
        let mut poly = Vec::new();
        self.characteristic_into(gains, &mut poly);
        // The roots of p(radius·z) are those of p divided by radius.
        let mut scale = 1.0;
        for c in &mut poly {
            *c *= scale;
            scale *= radius;
        }
        schur_stable_in_place(&mut poly, &mut Vec::new())
    }

    /// Spectral radius of the closed-loop matrix with `gains`.
    pub fn spectral_radius(&self, gains: Gains) -> f64 {
        spectral_radius(&self.characteristic_polynomial(gains))
    }
}

/// Reusable buffers of the Schur–Cohn test.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    poly: Vec<f64>,
    next: Vec<f64>,
}

/// Schur–Cohn test: whether every root of `poly` (ascending powers) lies
/// strictly inside the unit circle, i.e. spectral radius < 1. `O(n²)`, so a
/// map of 195 075 points costs milliseconds, where eigenvalues would cost
/// seconds. Agrees with [`spectral_radius`] (tested).
///
/// ```
/// use sim::stability::is_schur_stable;
/// assert!(is_schur_stable(&[0.25, -1.0, 1.0]));  // (z − 0.5)²
/// assert!(!is_schur_stable(&[-1.0, 0.0, 1.0]));  // z² − 1: roots ±1
/// ```
pub fn is_schur_stable(poly: &[f64]) -> bool {
    schur_stable_in_place(&mut poly.to_vec(), &mut Vec::new())
}

fn schur_stable_in_place(p: &mut Vec<f64>, next: &mut Vec<f64>) -> bool {
    while p.last() == Some(&0.0) {
        p.pop();
    }
    while p.len() > 1 {
        let (Some(&lead), Some(&constant)) = (p.last(), p.first()) else {
            return false;
        };
        // NaN coefficients fail this too: not stable.
        let inside = constant.abs() < lead.abs();
        if !inside {
            return false;
        }
        // p_{n−1}(z) = (c_n p(z) − c_0 p*(z)) / (z c_n)
        let n = p.len() - 1;
        let k = constant / lead;
        next.clear();
        next.extend((0..n).map(|j| p[j + 1] - k * p[n - j - 1]));
        std::mem::swap(p, next);
    }
    true
}

/// Largest modulus of the roots of `poly` (ascending powers), from the
/// eigenvalues of its companion matrix.
///
/// ```
/// let rho = sim::stability::spectral_radius(&[0.25, -1.0, 1.0]);
/// assert!((rho - 0.5).abs() < 1e-6);
/// ```
pub fn spectral_radius(poly: &[f64]) -> f64 {
    let mut p: Vec<f64> = poly.to_vec();
    while p.last() == Some(&0.0) {
        p.pop();
    }
    let n = p.len().saturating_sub(1);
    if n == 0 {
        return 0.0;
    }
    let lead = p[n];
    let mut companion = DMatrix::<f64>::zeros(n, n);
    for i in 1..n {
        companion[(i, i - 1)] = 1.0;
    }
    for i in 0..n {
        companion[(i, n - 1)] = -p[i] / lead;
    }
    // A non-finite coefficient, or a Schur iteration that does not
    // converge, is no radius at all: NaN, which callers count as unstable.
    // (nalgebra's `complex_eigenvalues` iterates without bound and never
    // returned on a companion matrix holding NaN: found by fuzzing.)
    if !companion.iter().all(|c| c.is_finite()) {
        return f64::NAN;
    }
    match companion.try_schur(f64::EPSILON, MAX_SCHUR_SWEEPS_PER_ROOT * n) {
        Some(schur) => schur
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max),
        None => f64::NAN,
    }
}

/// Iterations of the Schur decomposition allowed per root before the
/// spectral radius gives up (NaN): far more than a well-posed polynomial
/// takes (a few per root).
const MAX_SCHUR_SWEEPS_PER_ROOT: usize = 100;

fn multiply(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}
