//! Robustness of a loop from its exact sampled frequency response: gain,
//! phase and delay margins, and the maximum sensitivity (SEMANTICS §7).
//!
//! The loop transfer is `L(z) = C(z)·B(z)/(z^d A(z))` on the unit circle
//! `z = e^{jωΔt}`, `0 < ω ≤ π/Δt`, with the law's own controller
//! `C(z) = Kp + Ki·z/(z−1) + Kd·(z−1)/z` (no saturation) and the exact delay
//! — nothing is approximated by a Padé term.

use super::ClosedLoop;
use nalgebra::Complex;
use pid_core::Gains;

/// Points of the logarithmic frequency grid the search starts from.
const GRID: usize = 4000;
/// Points of the grid [`Robustness::admits`] checks on: the maps check
/// every grid point, and the peak is refined between grid points anyway.
const COARSE_GRID: usize = 400;
/// Points of the uniform grid [`ClosedLoop::noise_gain`] integrates on.
pub const NOISE_GRID: usize = 8192;
/// Lowest frequency of the grid, as a fraction of the Nyquist frequency.
const LOWEST: f64 = 1e-6;

/// The robustness figures of one gain set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins {
    /// Gain margin: the factor on the gains (all three) that brings the
    /// loop to its stability limit at the phase crossover; `None` when the
    /// Nyquist curve never crosses the negative real axis.
    pub gain_margin: Option<f64>,
    /// Frequency (rad/s) of that phase crossover.
    pub phase_crossover: Option<f64>,
    /// Phase margin (degrees) at the gain crossover of least margin;
    /// `None` when `|L|` never passes 1.
    pub phase_margin_deg: Option<f64>,
    /// Frequency (rad/s) of that gain crossover.
    pub gain_crossover: Option<f64>,
    /// The extra dead time (s) the loop tolerates before it is unstable:
    /// the least phase margin over frequency at the gain crossovers.
    pub delay_margin: Option<f64>,
    /// Maximum sensitivity `Ms = max |1/(1 + L)|`: the inverse of the
    /// Nyquist curve's closest distance to −1.
    pub max_sensitivity: f64,
    /// Frequency (rad/s) of `Ms`.
    pub max_sensitivity_frequency: f64,
}

impl Margins {
    /// The gain margin in dB.
    pub fn gain_margin_db(&self) -> Option<f64> {
        self.gain_margin.map(|g| 20.0 * g.log10())
    }

    /// `GM 10.2 dB, PM 61°, DM 2.1 s, Ms 1.62`.
    pub fn describe(&self) -> String {
        let or_none = |v: Option<f64>, unit: &str, digits: usize| {
            v.map_or("—".to_string(), |x| format!("{x:.digits$}{unit}"))
        };
        format!(
            "GM {}, PM {}, DM {}, Ms {:.2}",
            or_none(self.gain_margin_db(), " dB", 1),
            or_none(self.phase_margin_deg, "°", 0),
            or_none(self.delay_margin, " s", 2),
            self.max_sensitivity
        )
    }
}

/// Written by hand rather than derived: a reader of the margins wants the
/// gain margin in dB beside the factor, and the dB figure is computed, not
/// stored.
#[cfg(feature = "serde")]
impl serde::Serialize for Margins {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut s = serializer.serialize_struct("Margins", 8)?;
        s.serialize_field("gain_margin", &self.gain_margin)?;
        s.serialize_field("gain_margin_db", &self.gain_margin_db())?;
        s.serialize_field("phase_crossover", &self.phase_crossover)?;
        s.serialize_field("phase_margin_deg", &self.phase_margin_deg)?;
        s.serialize_field("gain_crossover", &self.gain_crossover)?;
        s.serialize_field("delay_margin", &self.delay_margin)?;
        s.serialize_field("max_sensitivity", &self.max_sensitivity)?;
        s.serialize_field("max_sensitivity_frequency", &self.max_sensitivity_frequency)?;
        s.end()
    }
}

/// A robustness constraint on the gains a tuner may run: a spectral radius
/// below a bound, and any of a largest `Ms`, a least phase margin and a
/// least gain margin. A gain set whose sampled loop is unstable never
/// satisfies an active constraint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Robustness {
    /// The shield: the spectral radius `ρ` must stay below this bound
    /// (`1.0`: stability alone; less: stability with a margin). With any
    /// other bound set and this one `None`, `ρ < 1` is still required.
    pub max_spectral_radius: Option<f64>,
    /// Largest maximum sensitivity.
    pub max_ms: Option<f64>,
    /// Least phase margin (degrees).
    pub min_phase_margin_deg: Option<f64>,
    /// Least gain margin (dB).
    pub min_gain_margin_db: Option<f64>,
}

impl Robustness {
    /// Whether the constraint asks for anything.
    pub fn is_active(&self) -> bool {
        self.max_spectral_radius.is_some()
            || self.max_ms.is_some()
            || self.min_phase_margin_deg.is_some()
            || self.min_gain_margin_db.is_some()
    }

    /// Whether `gains` satisfy the constraint on `closed_loop`: stable, and
    /// every bound met (a margin the loop does not have — no crossover — is
    /// met).
    ///
    /// ```
    /// use sim::stability::{ClosedLoop, Robustness};
    /// let lp = ClosedLoop::new(&sim::PlantModel::paper().discretize(1.0)?);
    /// let ms2 = Robustness { max_ms: Some(2.0), ..Robustness::default() };
    /// assert!(!ms2.admits(&lp, sim::paper_baseline())); // Ms ≈ 11
    /// assert!(ms2.admits(&lp, pid_core::Gains::new(1.0, 12.0, 3.0)?));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn admits(&self, closed_loop: &ClosedLoop, gains: Gains) -> bool {
        // The nominal loop first, then each member until one refuses: a
        // map's unstable half is decided by the nominal model alone.
        !self.is_active()
            || std::iter::once(closed_loop)
                .chain(closed_loop.members())
                .all(|lp| self.excess_on(lp, gains) <= 1.0)
    }

    /// How far `gains` are outside the constraint, as a ratio that is at
    /// most 1 inside it: the largest of `Ms/max_ms`, `min_pm/PM` and the
    /// gain-margin shortfall as a factor, capped at 2; a loop at or beyond
    /// the spectral-radius bound `ρ_max` (1 when none is set) scores
    /// `2 + 10 (ρ − ρ_max)` (`1 + 10 (ρ − ρ_max)` when only the bound is
    /// set). A tuner refused a proposal learns more from how far it was off
    /// than from a flat penalty.
    ///
    /// ```
    /// use sim::stability::{ClosedLoop, Robustness};
    /// let lp = ClosedLoop::new(&sim::PlantModel::paper().discretize(1.0)?);
    /// let baseline = sim::paper_baseline(); // ρ = 0.9905
    /// let stable = Robustness { max_spectral_radius: Some(1.0), ..Robustness::default() };
    /// let shield = Robustness { max_spectral_radius: Some(0.98), ..Robustness::default() };
    /// assert_eq!(stable.excess(&lp, baseline), 0.0);
    /// assert!((shield.excess(&lp, baseline) - 1.105).abs() < 1e-3);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn excess(&self, closed_loop: &ClosedLoop, gains: Gains) -> f64 {
        if !self.is_active() {
            return 0.0;
        }
        // The worst over the model set: a gain set admitted on the nominal
        // model and not on a plausible other one is not admitted.
        closed_loop
            .members()
            .iter()
            .fold(self.excess_on(closed_loop, gains), |worst, member| {
                worst.max(self.excess_on(member, gains))
            })
    }

    /// [`Robustness::excess`] on `closed_loop` alone, without its members.
    fn excess_on(&self, closed_loop: &ClosedLoop, gains: Gains) -> f64 {
        let bounded = self.max_ms.is_some()
            || self.min_phase_margin_deg.is_some()
            || self.min_gain_margin_db.is_some();
        let rho_max = self.max_spectral_radius.unwrap_or(1.0);
        // Decided by the O(n²) Schur–Cohn test; the eigenvalues, O(n³), only
        // for how far outside an unadmitted one lies (on the identified
        // heater's set of 11 models with dead times up to 34 samples, the
        // eigenvalues of every admitted candidate were most of `tune`'s
        // time). A degenerate polynomial (NaN) counts as unstable. The
        // score starts where the stable side ends — 2, the cap of the
        // bounds' ratios (which grow without limit towards instability),
        // or 1 for the spectral-radius bound alone — so it is continuous at
        // the edge.
        if !closed_loop.spectral_radius_below(gains, rho_max) {
            let edge = if bounded { 2.0 } else { 1.0 };
            let rho = closed_loop.spectral_radius(gains);
            // Never below the edge, where the two tests differ by rounding.
            let outside = if rho.is_nan() {
                10.0
            } else {
                (rho - rho_max).clamp(0.0, 10.0)
            };
            return edge + 10.0 * outside;
        }
        if !bounded {
            return 0.0;
        }
        let m = closed_loop.margins_on(gains, &closed_loop.grids().1);
        let ms = self.max_ms.map_or(0.0, |limit| m.max_sensitivity / limit);
        let pm = self.min_phase_margin_deg.map_or(0.0, |limit| {
            m.phase_margin_deg
                .map_or(0.0, |pm| if pm > 0.0 { limit / pm } else { 2.0 })
        });
        let gm = self.min_gain_margin_db.map_or(0.0, |limit| {
            m.gain_margin_db()
                .map_or(0.0, |gm| 10f64.powf((limit - gm) / 20.0))
        });
        ms.max(pm).max(gm).min(2.0)
    }
}

impl Robustness {
    /// The admissible gain set nearest `gains` on the segment from `anchor`
    /// (an admissible one), by bisection on the segment; `anchor` when it is
    /// not admissible either.
    ///
    /// ```
    /// use sim::stability::{ClosedLoop, Robustness};
    /// use pid_core::Gains;
    /// let lp = ClosedLoop::new(&sim::PlantModel::paper().discretize(1.0)?);
    /// let ms2 = Robustness { max_ms: Some(2.0), ..Robustness::default() };
    /// let safe = Gains::new(1.0, 12.0, 3.0)?;
    /// let p = ms2.project(&lp, safe, sim::paper_baseline());
    /// assert!(ms2.admits(&lp, p) && p.kp() > safe.kp());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn project(&self, closed_loop: &ClosedLoop, anchor: Gains, gains: Gains) -> Gains {
        nearest_admitted(anchor, gains, &mut |g| self.admits(closed_loop, g))
    }

    /// [`Robustness::project`] onto the gain sets that satisfy the
    /// constraint and `also` (a further check, such as an episode on a
    /// model). When `anchor` fails `also`, the bisection has no inside to
    /// start from: the projection is [`Robustness::project`]'s.
    ///
    /// ```
    /// use sim::stability::{ClosedLoop, Robustness};
    /// use pid_core::Gains;
    /// let lp = ClosedLoop::new(&sim::PlantModel::paper().discretize(1.0)?);
    /// let stable = Robustness { max_spectral_radius: Some(1.0), ..Robustness::default() };
    /// let (anchor, far) = (Gains::new(1.0, 12.0, 3.0)?, Gains::new(3.0, 12.0, 3.0)?);
    /// let p = stable.project_where(&lp, anchor, far, |g| g.kp() <= 2.0);
    /// assert!(p.kp() <= 2.0 && p.kp() > 1.99);
    /// // An anchor that fails the check: the constraint's projection alone.
    /// let q = stable.project_where(&lp, anchor, far, |g| g.kp() > 5.0);
    /// assert_eq!(q, stable.project(&lp, anchor, far));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn project_where(
        &self,
        closed_loop: &ClosedLoop,
        anchor: Gains,
        gains: Gains,
        mut also: impl FnMut(Gains) -> bool,
    ) -> Gains {
        if !also(anchor) {
            return self.project(closed_loop, anchor, gains);
        }
        // The anchor passed `also` above: not checked (run) again.
        nearest_admitted(anchor, gains, &mut |g| {
            self.admits(closed_loop, g) && (g == anchor || also(g))
        })
    }
}

/// The gain set nearest `gains` on the segment from `anchor` that
/// `admits`, by bisection; `anchor` when it is not admitted either.
fn nearest_admitted(anchor: Gains, gains: Gains, admits: &mut dyn FnMut(Gains) -> bool) -> Gains {
    let at = |t: f32| {
        Gains::new(
            anchor.kp() + t * (gains.kp() - anchor.kp()),
            anchor.ti() + t * (gains.ti() - anchor.ti()),
            anchor.td() + t * (gains.td() - anchor.td()),
        )
        .unwrap_or(anchor)
    };
    if admits(gains) {
        return gains;
    }
    if !admits(anchor) {
        return anchor;
    }
    let (mut inside, mut outside) = (0.0f32, 1.0f32);
    for _ in 0..12 {
        let mid = 0.5 * (inside + outside);
        if admits(at(mid)) {
            inside = mid;
        } else {
            outside = mid;
        }
    }
    at(inside)
}

/// `Σ c_k z^k` (ascending coefficients) at `z`.
fn evaluate(coefficients: &[f64], z: Complex<f64>) -> Complex<f64> {
    coefficients
        .iter()
        .rev()
        .fold(Complex::new(0.0, 0.0), |acc, &c| acc * z + c)
}

/// The margins' logarithmic frequency grid with what does not depend on
/// the gains computed once per loop: each frequency's `z = e^{jωΔt}` and the
/// plant's numerator and denominator there. A gain set then costs its
/// controller's `C(z)` per point; the sines and the polynomials were 60 %
/// of `tradeoff`'s time (perf, the FOPDT example). The values are the ones
/// [`ClosedLoop::loop_response`] computes, to the bit.
#[derive(Clone, Debug, PartialEq)]
struct FrequencyGrid {
    omegas: Vec<f64>,
    z: Vec<Complex<f64>>,
    num: Vec<Complex<f64>>,
    den: Vec<Complex<f64>>,
}

impl FrequencyGrid {
    /// `points` frequencies from `LOWEST·π/Δt` to `π/Δt` for the plant
    /// `num/den` (ascending powers of `z`).
    fn new(points: usize, sample_time: f64, num: &[f64], den: &[f64]) -> Self {
        let nyquist = std::f64::consts::PI / sample_time;
        let omegas: Vec<f64> = (0..points)
            .map(|i| nyquist * LOWEST.powf(1.0 - i as f64 / (points - 1) as f64))
            .collect();
        Self::at(omegas, sample_time, num, den)
    }

    /// The grid of the frequencies `omegas`.
    fn at(omegas: Vec<f64>, sample_time: f64, num: &[f64], den: &[f64]) -> Self {
        let z: Vec<Complex<f64>> = omegas
            .iter()
            .map(|&w| Complex::from_polar(1.0, w * sample_time))
            .collect();
        Self {
            num: z.iter().map(|&z| evaluate(num, z)).collect(),
            den: z.iter().map(|&z| evaluate(den, z)).collect(),
            omegas,
            z,
        }
    }

    /// The margins' fine grid ([`ClosedLoop::margins`]).
    fn fine(sample_time: f64, num: &[f64], den: &[f64]) -> Self {
        Self::new(GRID, sample_time, num, den)
    }

    /// The coarse grid of [`Robustness::admits`].
    fn coarse(sample_time: f64, num: &[f64], den: &[f64]) -> Self {
        Self::new(COARSE_GRID, sample_time, num, den)
    }

    /// The noise gain's uniform grid: [`NOISE_GRID`] midpoints of
    /// `(0, π/Δt)`.
    fn uniform(sample_time: f64, num: &[f64], den: &[f64]) -> Self {
        let step = std::f64::consts::PI / sample_time / NOISE_GRID as f64;
        let omegas: Vec<f64> = (0..NOISE_GRID).map(|k| (k as f64 + 0.5) * step).collect();
        Self::at(omegas, sample_time, num, den)
    }
}

/// A loop's fine, coarse and uniform (noise) [`FrequencyGrid`]s, built on the first margins
/// asked of it (a loop built only for its spectral radius, or one of a
/// long delay whose polynomials cost most to evaluate, pays nothing), and
/// shared by its clones.
#[derive(Clone, Debug, Default)]
pub(crate) struct Grids(
    std::sync::OnceLock<std::sync::Arc<(FrequencyGrid, FrequencyGrid, FrequencyGrid)>>,
);

/// The grids are a function of the loop's plant and sample time, which the
/// loop's other fields compare: whether they have been built yet is no
/// difference between two loops.
impl PartialEq for Grids {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl ClosedLoop {
    /// `L(e^{jωΔt})` with `gains`.
    ///
    /// ```
    /// use sim::stability::ClosedLoop;
    /// let lp = ClosedLoop::new(&sim::PlantModel::paper().discretize(1.0)?);
    /// let l = lp.loop_response(sim::paper_baseline(), 1e-3);
    /// assert!(l.norm() > 100.0); // the integrator at low frequency
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn loop_response(&self, gains: Gains, omega: f64) -> Complex<f64> {
        let z = Complex::from_polar(1.0, omega * self.sample_time);
        self.controller_response(gains, omega) * evaluate(&self.plant_num, z)
            / evaluate(&self.plant_den, z)
    }

    /// `C(e^{jωΔt})`: the law's own controller with `gains`.
    pub fn controller_response(&self, gains: Gains, omega: f64) -> Complex<f64> {
        let z = Complex::from_polar(1.0, omega * self.sample_time);
        self.controller_at(self.coefficients(gains), z)
    }

    /// `C(z)` of the law's coefficients `(kp, ki, kd)`.
    fn controller_at(&self, (kp, ki, kd): (f64, f64, f64), z: Complex<f64>) -> Complex<f64> {
        let one = Complex::new(1.0, 0.0);
        kp + ki * z / (z - one) + kd * (z - one) / (z - self.filter_pole())
    }

    /// How much the controller amplifies white measurement noise: the RMS
    /// of `u` per unit RMS of noise on `y` in closed loop, the H2 norm of
    /// `C/(1 + L)` on the unit circle, `√((1/π) ∫₀^π |C S|² dθ)` on a
    /// uniform grid of [`NOISE_GRID`] midpoints; `∞` for an unstable loop.
    /// A `Kp·τD/Δt` derivative makes it large: it is what a sensor's noise
    /// costs the actuator.
    ///
    /// ```
    /// use sim::stability::ClosedLoop;
    /// let lp = ClosedLoop::new(&sim::PlantModel::paper().discretize(1.0)?);
    /// let pi = lp.noise_gain(pid_core::Gains::new(1.0, 10.0, 0.0)?);
    /// let pid = lp.noise_gain(pid_core::Gains::new(1.0, 10.0, 5.0)?);
    /// assert!(pid > 5.0 * pi); // the derivative's noise
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn noise_gain(&self, gains: Gains) -> f64 {
        if self.spectral_radius(gains) >= 1.0 {
            return f64::INFINITY;
        }
        self.noise_power_on_grid(gains).sqrt()
    }

    /// The square of [`Self::noise_gain`] for a loop that the Schur–Cohn
    /// test finds stable (`O(n²)` where the eigenvalues of `noise_gain`'s
    /// check are `O(n³)`: this is an `[objective] effort` episode's
    /// part of the cost, paid per episode); `None` for an unstable one.
    pub fn noise_power(&self, gains: Gains) -> Option<f64> {
        (!self.is_unstable(gains)).then(|| self.noise_power_on_grid(gains))
    }

    /// `(1/π) ∫₀^π |C S|² dθ` on the uniform grid of [`NOISE_GRID`]
    /// midpoints, whose `z` and plant polynomials are computed once per
    /// loop; the same values as `controller_response`/`loop_response`
    /// point by point, to the bit.
    fn noise_power_on_grid(&self, gains: Gains) -> f64 {
        let grid = &self.grids().2;
        let coefficients = self.coefficients(gains);
        let one = Complex::new(1.0, 0.0);
        grid.z
            .iter()
            .zip(grid.num.iter().zip(&grid.den))
            .map(|(&z, (&num, &den))| {
                let c = self.controller_at(coefficients, z);
                (c / (one + c * num / den)).norm_sqr()
            })
            .sum::<f64>()
            / NOISE_GRID as f64
    }

    /// Gain, phase and delay margins and `Ms` of `gains`, from a
    /// logarithmic grid of [`GRID`] frequencies up to Nyquist, each
    /// crossover and the peak of `|S|` refined by bisection.
    ///
    /// ```
    /// use sim::stability::ClosedLoop;
    /// let lp = ClosedLoop::new(&sim::PlantModel::paper().discretize(1.0)?);
    /// let m = lp.margins(sim::paper_baseline());
    /// // The paper's baseline: only just stable, and fragile.
    /// assert!(m.gain_margin.unwrap() > 1.0 && m.gain_margin.unwrap() < 1.2);
    /// assert!(m.max_sensitivity > 5.0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn margins(&self, gains: Gains) -> Margins {
        self.margins_on(gains, &self.grids().0)
    }

    /// The margins' grids, built on first use.
    fn grids(&self) -> &(FrequencyGrid, FrequencyGrid, FrequencyGrid) {
        self.grids.0.get_or_init(|| {
            std::sync::Arc::new((
                FrequencyGrid::fine(self.sample_time, &self.plant_num, &self.plant_den),
                FrequencyGrid::coarse(self.sample_time, &self.plant_num, &self.plant_den),
                FrequencyGrid::uniform(self.sample_time, &self.plant_num, &self.plant_den),
            ))
        })
    }

    /// [`ClosedLoop::margins`] from the frequencies of `grid`.
    fn margins_on(&self, gains: Gains, grid: &FrequencyGrid) -> Margins {
        let nyquist = std::f64::consts::PI / self.sample_time;
        let omegas = &grid.omegas;
        let points = omegas.len();
        let response = |w: f64| self.loop_response(gains, w);
        let coefficients = self.coefficients(gains);
        let values: Vec<Complex<f64>> = grid
            .z
            .iter()
            .zip(grid.num.iter().zip(&grid.den))
            .map(|(&z, (&num, &den))| self.controller_at(coefficients, z) * num / den)
            .collect();

        let mut phase_crossover: Option<(f64, f64)> = None; // (ω, |L|)
        let mut gain_crossover: Option<(f64, f64, f64)> = None; // (ω, PM°, delay)
        let mut consider_gain = |w: f64| {
            let l = response(w);
            let pm = (l.arg() + std::f64::consts::PI).to_degrees();
            let pm = if pm > 180.0 { pm - 360.0 } else { pm };
            let delay = pm.to_radians().max(0.0) / w;
            if gain_crossover.is_none_or(|(_, p, _)| pm < p) {
                gain_crossover = Some((w, pm, delay));
            }
        };
        for (pair, w) in values.windows(2).zip(omegas.windows(2)) {
            let (a, b) = (pair[0], pair[1]);
            // |L| passes 1.
            if (a.norm() - 1.0) * (b.norm() - 1.0) <= 0.0 && a.norm() != b.norm() {
                consider_gain(bisect(w[0], w[1], |x| response(x).norm() - 1.0));
            }
            // The curve crosses the negative real axis.
            if a.im * b.im <= 0.0 && a.im != b.im && (a.re < 0.0 || b.re < 0.0) {
                let x = bisect(w[0], w[1], |x| response(x).im);
                let l = response(x);
                if l.re < 0.0 && phase_crossover.is_none_or(|(_, m)| l.norm() > m) {
                    phase_crossover = Some((x, l.norm()));
                }
            }
        }
        // At Nyquist, z = −1, L is real: a crossing there is no sign change
        // on the grid.
        let at_nyquist = response(nyquist);
        if at_nyquist.re < 0.0 && phase_crossover.is_none_or(|(_, m)| at_nyquist.re.abs() > m) {
            phase_crossover = Some((nyquist, at_nyquist.re.abs()));
        }
        let sensitivity = |w: f64| 1.0 / (Complex::new(1.0, 0.0) + response(w)).norm();
        let (peak_at, _) = values.iter().enumerate().fold((0, 0.0), |best, (i, l)| {
            let s = 1.0 / (Complex::new(1.0, 0.0) + l).norm();
            if s > best.1 { (i, s) } else { best }
        });
        let low = omegas[peak_at.saturating_sub(1)];
        let high = omegas[(peak_at + 1).min(points - 1)];
        let peak = golden_max(low, high, sensitivity);
        Margins {
            gain_margin: phase_crossover.map(|(_, magnitude)| 1.0 / magnitude),
            phase_crossover: phase_crossover.map(|(w, _)| w),
            phase_margin_deg: gain_crossover.map(|(_, pm, _)| pm),
            gain_crossover: gain_crossover.map(|(w, _, _)| w),
            delay_margin: gain_crossover.map(|(_, _, d)| d),
            max_sensitivity: sensitivity(peak),
            max_sensitivity_frequency: peak,
        }
    }
}

/// A root of `f` between `lo` and `hi`, where `f` changes sign.
fn bisect(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let sign_lo = f(lo).signum();
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if f(mid).signum() == sign_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The maximiser of `f` on `[lo, hi]` by golden-section search.
fn golden_max(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let a = hi - ratio * (hi - lo);
        let b = lo + ratio * (hi - lo);
        if f(a) > f(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PlantModel;

    /// `y_{n+1} = a y_n + b u_n` under P control `Kp`: `L = Kp b/(z − a)`.
    fn first_order(a: f64, kp: f32) -> (ClosedLoop, Gains) {
        // K/(τs + 1) at Δt = 1 has a = e^{−1/τ}, b = K(1 − a).
        let tau = -1.0 / a.ln();
        let gain = 0.2 / (1.0 - a);
        let model = PlantModel::fopdt(gain, tau, 0.0).unwrap();
        let lp = ClosedLoop::new(&model.discretize(1.0).unwrap());
        (lp, Gains::new(kp, 0.0, 0.0).unwrap())
    }

    #[test]
    fn a_first_order_loop_matches_its_hand_derived_margins() {
        // a = 0.8, b = 0.2, Kp = 2 (Kp b = 0.4), derived by hand:
        // phase crossover at z = −1: |L| = 0.4/1.8, GM = 4.5;
        // |L| = 1 where cos ω = (1 + a² − (Kp b)²)/(2a) = 0.925,
        // PM = 180° − arg(e^{jω} − a), delay margin = PM/ω;
        // Ms at z = −1: (1 + a)/(1 + a − Kp b) = 1.8/1.4.
        let (lp, gains) = first_order(0.8, 2.0);
        let m = lp.margins(gains);
        let close = |a: f64, b: f64, tol: f64| assert!((a - b).abs() < tol, "{a} vs {b}");
        close(m.gain_margin.unwrap(), 4.5, 1e-6);
        close(m.phase_crossover.unwrap(), std::f64::consts::PI, 1e-6);
        let w = 0.925f64.acos();
        let pm = 180.0 - (w.sin()).atan2(w.cos() - 0.8).to_degrees();
        close(m.gain_crossover.unwrap(), w, 1e-6);
        close(m.phase_margin_deg.unwrap(), pm, 1e-6);
        close(m.delay_margin.unwrap(), pm.to_radians() / w, 1e-6);
        close(m.max_sensitivity, 1.8 / 1.4, 1e-6);
    }

    #[test]
    fn the_gain_margin_takes_the_exact_loop_to_its_stability_limit() {
        // Scaling every gain by GM puts a closed-loop root on the unit circle.
        let lp = ClosedLoop::new(&PlantModel::paper().discretize(1.0).unwrap());
        for gains in [
            crate::paper_baseline(),
            Gains::new(2.0, 12.0, 3.0).unwrap(),
            Gains::new(1.0, 0.0, 0.0).unwrap(),
        ] {
            let m = lp.margins(gains);
            let gm = m.gain_margin.unwrap() as f32;
            let scaled = Gains::new(gains.kp() * gm, gains.ti(), gains.td()).unwrap();
            let rho = lp.spectral_radius(scaled);
            assert!((rho - 1.0).abs() < 1e-4, "{gains:?}: ρ at GM = {rho}");
            // Ms agrees with a dense direct evaluation of |1/(1 + L)|.
            let dense = (1..200_000)
                .map(|i| lp.loop_response(gains, std::f64::consts::PI * i as f64 / 200_000.0))
                .map(|l| 1.0 / (Complex::new(1.0, 0.0) + l).norm())
                .fold(0.0, f64::max);
            assert!(m.max_sensitivity >= dense - 1e-9 && m.max_sensitivity < dense * 1.0001);
        }
    }
}
