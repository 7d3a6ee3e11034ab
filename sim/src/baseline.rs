//! A safe starting point for any plant: a first-order reduction by the
//! area method, the AMIGO PID rules on it, and the exact stability check
//! (docs/LOOP.md, "Derived baseline").

use crate::stability::ClosedLoop;
use crate::{Direction, ModelError, PlantModel};
use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::neldermead::NelderMead;
use nalgebra::DVector;
use pid_core::Gains;
use std::fmt;

/// `K e^(−L s)/(T s + 1)` or `k e^(−L s)/s`: what the tuning rules take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reduction {
    /// A self-regulating plant as FOPDT.
    FirstOrder {
        /// Static gain `K`.
        gain: f64,
        /// Time constant `T` (s).
        time_constant: f64,
        /// Apparent dead time `L` (s).
        dead_time: f64,
    },
    /// A plant with one integrator as `k e^(−L s)/s`.
    Integrating {
        /// Velocity gain `k` (output units per input unit per second).
        gain: f64,
        /// Apparent dead time `L` (s): the delay plus every lag.
        dead_time: f64,
    },
}

/// No safe baseline could be derived.
#[derive(Clone, Debug, PartialEq)]
pub enum DesignError {
    /// The plant model is unusable.
    Model(ModelError),
    /// The search found no PID gain set that makes the sampled loop stable
    /// with margin.
    NotStabilisable {
        /// The smallest spectral radius the search found.
        spectral_radius: f64,
    },
    /// The loop's characteristic polynomial is too long to search
    /// (open-loop unstable plant with a long delay).
    TooLongToSearch {
        /// Its degree.
        degree: usize,
    },
}

impl fmt::Display for DesignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Model(e) => write!(f, "{e}"),
            Self::NotStabilisable { spectral_radius } => write!(
                f,
                "no stabilising PID found for this plant at this sample time: the most stable \
                 gain set a search over Kp, τI, τD found has spectral radius {spectral_radius:.4}; \
                 give a [baseline] that stabilises it"
            ),
            Self::TooLongToSearch { degree } => write!(
                f,
                "the plant is open-loop unstable and its sampled loop has degree {degree}: \
                 too long to search for a stabilising PID; give [baseline]"
            ),
        }
    }
}

impl std::error::Error for DesignError {}

impl From<ModelError> for DesignError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

/// A derived baseline and how it was found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derivation {
    /// The gains.
    pub gains: Gains,
    /// The controller action they are for.
    pub direction: Direction,
    /// Spectral radius of their sampled closed loop (< 1).
    pub spectral_radius: f64,
    /// The reduction the rule was applied to; `None` when the gains come
    /// from the stabilising search.
    pub reduction: Option<Reduction>,
    /// How many times the rule's `Kp` was scaled by 0.7 to make the loop
    /// stable.
    pub detuned: u32,
}

/// Most degree of a characteristic polynomial the stabilising search takes.
const MAX_SEARCH_DEGREE: usize = 200;

impl Reduction {
    /// The area method (Åström & Hägglund): `T_ar = −G'(0)/G(0)` from the
    /// coefficients, `T = e·∫₀^{T_ar} y dt / K` from the unit step
    /// response, `L = T_ar − T`. An integrating plant `G₁(s)/s` keeps
    /// `k = G₁(0)` and lumps all of `T_ar(G₁)` into `L`. `None` for plants
    /// with unstable poles or more than one integrator.
    ///
    /// ```
    /// use sim::{PlantModel, Reduction};
    /// let Some(Reduction::FirstOrder { gain, time_constant, dead_time }) =
    ///     Reduction::of(&PlantModel::fopdt(2.0, 10.0, 3.0)?)
    /// else { panic!() };
    /// assert!((gain - 2.0).abs() < 1e-12);
    /// assert!((time_constant - 10.0).abs() < 1e-3 && (dead_time - 3.0).abs() < 1e-3);
    /// # Ok::<(), sim::ModelError>(())
    /// ```
    pub fn of(model: &PlantModel) -> Option<Self> {
        if !model.is_open_loop_stable() {
            return None;
        }
        match model.integrators() {
            0 => {
                let gain = model.static_gain();
                let residence = residence_time(model);
                // A zero in the right half-plane can make `−G'(0)/G(0)`
                // negative: no first-order reduction then (found by fuzzing;
                // `clamp` panics on an empty interval).
                if !(residence.is_finite() && residence > 0.0) {
                    return None;
                }
                let area = step_area(model, residence);
                let time_constant = (std::f64::consts::E * area / gain).clamp(0.0, residence);
                Some(Self::FirstOrder {
                    gain,
                    time_constant,
                    dead_time: residence - time_constant,
                })
            }
            1 => {
                let rest = model.without_integrators();
                let dead_time = residence_time(&rest);
                (dead_time.is_finite() && dead_time >= 0.0).then(|| Self::Integrating {
                    gain: rest.static_gain(),
                    dead_time,
                })
            }
            _ => None,
        }
    }

    /// AMIGO PID (Åström & Hägglund 2006, ideal form, as the core runs it)
    /// with `L` lengthened by `Δt/2`, the average delay of the hold. The
    /// rules aim at a maximum sensitivity of about 1.4: a conservative loop.
    pub fn amigo(&self, sample_time: f64) -> [f64; 3] {
        let l = self.sampled_dead_time(sample_time);
        match *self {
            Self::FirstOrder {
                gain,
                time_constant: t,
                ..
            } => [
                (0.2 + 0.45 * t / l) / gain.abs(),
                (0.4 * l + 0.8 * t) / (l + 0.1 * t) * l,
                0.5 * l * t / (0.3 * l + t),
            ],
            Self::Integrating { gain, .. } => [0.45 / (gain.abs() * l), 8.0 * l, 0.5 * l],
        }
    }

    /// Skogestad's SIMC PI with `τc = L` (`L` lengthened by `Δt/2`):
    /// `Kc = T/(K·2L)`, `τI = min(T, 8L)`; for the integrating reduction
    /// `Kc = 1/(k·2L)`, `τI = 8L`.
    pub fn simc_pi(&self, sample_time: f64) -> [f64; 3] {
        // τc = L: the same bits as `T/(K·2L)`, `min(T, 8L)` (the factors
        // of 2 are exact).
        self.simc_pi_at(self.sampled_dead_time(sample_time), sample_time)
    }

    /// Skogestad's SIMC PI for a closed-loop time constant `tau_c`:
    /// `Kc = T/(K(τc + L))`, `τI = min(T, 4(τc + L))`; for the integrating
    /// reduction `Kc = 1/(k(τc + L))`, `τI = 4(τc + L)` (`L` lengthened by
    /// `Δt/2`). [`Reduction::simc_pi`] is `τc = L`. A larger `τc` is a
    /// slower, more robust loop: `pidtune tradeoff` chooses it for an `Ms`.
    ///
    /// ```
    /// # use sim::{PlantModel, Reduction};
    /// let r = Reduction::of(&PlantModel::fopdt(2.0, 10.0, 3.0)?).unwrap();
    /// let l = 3.0 + 0.25; // L + Δt/2 at Δt = 0.5
    /// let [kp, ti, _] = r.simc_pi_at(l, 0.5);
    /// let [kp0, ti0, _] = r.simc_pi(0.5);
    /// assert!((kp - kp0).abs() < 1e-3 * kp0 && (ti - ti0).abs() < 1e-3 * ti0);
    /// # Ok::<(), sim::ModelError>(())
    /// ```
    pub fn simc_pi_at(&self, tau_c: f64, sample_time: f64) -> [f64; 3] {
        let l = self.sampled_dead_time(sample_time);
        match *self {
            Self::FirstOrder {
                gain,
                time_constant: t,
                ..
            } => [
                t / (gain.abs() * (tau_c + l)),
                t.min(4.0 * (tau_c + l)),
                0.0,
            ],
            Self::Integrating { gain, .. } => {
                [1.0 / (gain.abs() * (tau_c + l)), 4.0 * (tau_c + l), 0.0]
            }
        }
    }

    /// IMC PID for the first-order reduction with filter time constant
    /// `tau_c` (Rivera, Morari & Skogestad 1986; Seborg et al., Table 12.1,
    /// with a first-order Padé approximation of the dead time):
    /// `Kc = (2T + L)/(K(2τc + L))`, `τI = T + L/2`, `τD = TL/(2T + L)`, in the
    /// ideal form the core runs. `None` for the integrating reduction.
    pub fn imc_pid_at(&self, tau_c: f64, sample_time: f64) -> Option<[f64; 3]> {
        let l = self.sampled_dead_time(sample_time);
        match *self {
            Self::FirstOrder {
                gain,
                time_constant: t,
                ..
            } => Some([
                (2.0 * t + l) / (gain.abs() * (2.0 * tau_c + l)),
                t + l / 2.0,
                t * l / (2.0 * t + l),
            ]),
            Self::Integrating { .. } => None,
        }
    }

    /// `L + Δt/2`: the apparent dead time with the hold's average delay.
    fn sampled_dead_time(&self, sample_time: f64) -> f64 {
        let dead_time = match *self {
            Self::FirstOrder { dead_time, .. } | Self::Integrating { dead_time, .. } => dead_time,
        };
        dead_time + sample_time / 2.0
    }

    /// A time scale of the plant: `T + L`, or `L` for the integrating one.
    pub fn time_scale(&self) -> f64 {
        match *self {
            Self::FirstOrder {
                time_constant,
                dead_time,
                ..
            } => time_constant + dead_time,
            Self::Integrating { dead_time, .. } => dead_time,
        }
    }
}

/// `−G'(0)/G(0) = θ + a₁/a₀ − b₁/b₀` (ascending coefficients).
fn residence_time(model: &PlantModel) -> f64 {
    let ratio = |c: &[f64]| match c {
        [.., b1, b0] if *b0 != 0.0 => b1 / b0,
        _ => 0.0,
    };
    model.dead_time() + ratio(model.denominator()) - ratio(model.numerator())
}

/// `∫₀^{t} y dt` of the unit step response, by the exact hold at a step of
/// `t/4000` and the trapezoidal rule.
fn step_area(model: &PlantModel, t: f64) -> f64 {
    let active = t - model.dead_time();
    if active <= 0.0 {
        return 0.0;
    }
    let steps = 4000;
    let Ok(rational) = PlantModel::rational(model.numerator(), model.denominator(), 0.0) else {
        return 0.0;
    };
    let Ok(discrete) = rational.discretize(active / f64::from(steps)) else {
        return 0.0;
    };
    let (a, b, c) = (discrete.a(), discrete.b(), discrete.c());
    let mut x = DVector::<f64>::zeros(b.len());
    let (mut area, mut last) = (0.0, 0.0);
    for _ in 0..steps {
        x = a * &x + b;
        let y = c.dot(&x);
        area += (last + y) / 2.0;
        last = y;
    }
    area * active / f64::from(steps)
}

/// A stable baseline for `model` at `sample_time`, checked on the exact
/// sampled closed loop: AMIGO on the area-method reduction, its `Kp`
/// scaled by 0.7 until the loop is stable; for plants the reduction does
/// not cover (unstable poles, several integrators), the most stable gain
/// set a Nelder–Mead search over `log Kp, log τI, log τD` finds, in both
/// directions.
///
/// ```
/// use sim::{PlantModel, derive_baseline};
/// let d = derive_baseline(&PlantModel::fopdt(2.0, 10.0, 3.0)?, 0.5, None)?;
/// assert!(d.spectral_radius < 1.0 && d.detuned == 0);
/// // 1/(s − 1): unstable, yet a PID stabilises it.
/// let unstable = PlantModel::rational(&[1.0], &[1.0, -1.0], 0.0)?;
/// assert!(derive_baseline(&unstable, 0.1, None)?.spectral_radius < 1.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`DesignError`]: no stabilising PID, or too long a loop to search.
pub fn derive_baseline(
    model: &PlantModel,
    sample_time: f64,
    direction: Option<Direction>,
) -> Result<Derivation, DesignError> {
    let discrete = model.discretize(sample_time)?;
    if let Some(reduction) = Reduction::of(model) {
        let direction = direction.unwrap_or(if model.low_frequency_sign() < 0.0 {
            Direction::Reverse
        } else {
            Direction::Direct
        });
        let closed_loop = seen_loop(&discrete, direction);
        let [kp, ti, td] = reduction.amigo(sample_time);
        for detuned in 0..20 {
            let scale = 0.7f64.powi(detuned);
            if let Ok(gains) = Gains::new((kp * scale) as f32, ti as f32, td as f32) {
                let spectral_radius = closed_loop.spectral_radius(gains);
                if spectral_radius < 1.0 {
                    return Ok(Derivation {
                        gains,
                        direction,
                        spectral_radius,
                        reduction: Some(reduction),
                        detuned: detuned as u32,
                    });
                }
            }
        }
    }
    search(model, &discrete, sample_time, direction)
}

fn seen_loop(discrete: &crate::DiscreteModel, direction: Direction) -> ClosedLoop {
    match direction {
        Direction::Direct => ClosedLoop::new(discrete),
        Direction::Reverse => ClosedLoop::new(&discrete.negated()),
    }
}

/// The search's objective: the spectral radius over `ln Kp, ln τI, ln τD`,
/// each clamped into a box around the plant's scales so that the search
/// cannot drift to degenerate gains (a vanishing `Kp` with a huge `τD`).
#[derive(Clone, Copy)]
struct Radius<'a> {
    closed_loop: &'a ClosedLoop,
    /// `[lo, hi]` of each logarithm.
    bounds: [[f64; 2]; 3],
}

impl Radius<'_> {
    fn gains(&self, p: &[f64]) -> Option<Gains> {
        let value = |i: usize| {
            let [lo, hi] = self.bounds[i];
            p.get(i).map_or(lo, |v| v.clamp(lo, hi)).exp() as f32
        };
        Gains::new(value(0), value(1), value(2)).ok()
    }
}

impl CostFunction for Radius<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Self::Param) -> Result<f64, Error> {
        Ok(self
            .gains(p)
            .map_or(f64::INFINITY, |g| self.closed_loop.spectral_radius(g)))
    }
}

/// A searched baseline must have `ρ ≤ 1 − SEARCH_MARGIN`: a loop that only
/// just decays is no fallback.
const SEARCH_MARGIN: f64 = 1e-3;

fn search(
    model: &PlantModel,
    discrete: &crate::DiscreteModel,
    sample_time: f64,
    direction: Option<Direction>,
) -> Result<Derivation, DesignError> {
    let degree = discrete.order() + discrete.delay() + 2;
    if degree > MAX_SEARCH_DEGREE {
        return Err(DesignError::TooLongToSearch { degree });
    }
    let gain_scale = {
        let lowest = |c: &[f64]| c.iter().rev().find(|v| **v != 0.0).map_or(1.0, |v| v.abs());
        lowest(model.denominator()) / lowest(model.numerator())
    };
    let time_scale = model.dead_time().max(sample_time)
        + model
            .poles()
            .iter()
            .filter(|p| p.norm() > 1e-12)
            .map(|p| 1.0 / p.norm())
            .sum::<f64>();
    let bounds = [
        [(1e-3 * gain_scale).ln(), (1e3 * gain_scale).ln()],
        [sample_time.ln(), (100.0 * time_scale).ln()],
        [(sample_time / 100.0).ln(), (10.0 * time_scale).ln()],
    ];
    let directions: &[Direction] = match direction {
        Some(d) => &[d][..],
        None => &[Direction::Direct, Direction::Reverse],
    };
    let mut best: Option<(f64, Gains, Direction)> = None;
    for &dir in directions {
        let closed_loop = seen_loop(discrete, dir);
        let objective = Radius {
            closed_loop: &closed_loop,
            bounds,
        };
        for kp in [0.1, 1.0, 10.0] {
            for ti in [1.0, 4.0] {
                let x0 = vec![
                    (kp * gain_scale).ln(),
                    (ti * time_scale).ln(),
                    (0.25 * time_scale).ln(),
                ];
                let Some((radius, gains)) = minimise(&objective, x0) else {
                    continue;
                };
                if best.is_none_or(|(r, _, _)| radius < r) {
                    best = Some((radius, gains, dir));
                }
            }
        }
    }
    match best {
        Some((spectral_radius, gains, direction)) if spectral_radius <= 1.0 - SEARCH_MARGIN => {
            Ok(Derivation {
                gains,
                direction,
                spectral_radius,
                reduction: None,
                detuned: 0,
            })
        }
        other => Err(DesignError::NotStabilisable {
            spectral_radius: other.map_or(f64::INFINITY, |(r, _, _)| r),
        }),
    }
}

fn minimise(objective: &Radius<'_>, x0: Vec<f64>) -> Option<(f64, Gains)> {
    let mut simplex = vec![x0.clone()];
    for i in 0..x0.len() {
        let mut vertex = x0.clone();
        vertex[i] += 0.5;
        simplex.push(vertex);
    }
    let solver = NelderMead::new(simplex).with_sd_tolerance(1e-8).ok()?;
    let result = Executor::new(*objective, solver)
        .configure(|state| state.max_iters(300))
        .run()
        .ok()?;
    let best = result.state.best_param.as_ref()?;
    let gains = objective.gains(best)?;
    Some((objective.closed_loop.spectral_radius(gains), gains))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduction_of_a_double_lag_matches_the_area_method_by_hand() {
        // 1/(s+1)²: T_ar = 2; y = 1 − e^{−t}(1 + t), and
        // ∫₀² y dt = 2 − [−e^{−t}(2 + t)]₀² = 4e^{−2}.
        let model = PlantModel::sopdt(1.0, 1.0, 1.0, 0.0).unwrap();
        let Some(Reduction::FirstOrder {
            time_constant,
            dead_time,
            ..
        }) = Reduction::of(&model)
        else {
            panic!("self-regulating")
        };
        let area = 4.0 * (-2.0f64).exp();
        let expected = std::f64::consts::E * area;
        assert!((time_constant - expected).abs() < 1e-5, "{time_constant}");
        assert!((dead_time - (2.0 - expected)).abs() < 1e-5);
    }

    #[test]
    fn an_integrator_with_lag_lumps_the_lag_into_the_delay() {
        let model = PlantModel::integrating(0.5, 2.0, 1.0).unwrap();
        assert_eq!(
            Reduction::of(&model),
            Some(Reduction::Integrating {
                gain: 0.5,
                dead_time: 3.0
            })
        );
    }

    #[test]
    fn unstable_plants_have_no_reduction_and_are_searched() {
        let model = PlantModel::rational(&[1.0], &[1.0, -1.0], 0.0).unwrap();
        assert_eq!(Reduction::of(&model), None);
        let d = derive_baseline(&model, 0.1, None).unwrap();
        assert_eq!(d.reduction, None);
        assert!(d.spectral_radius < 1.0);
        // A pure P of gain > 1 is what stabilises 1/(s − 1).
        assert!(d.gains.kp() > 1.0);
    }
}
