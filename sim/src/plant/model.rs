//! Continuous plant models with dead time, and their exact ZOH
//! discretisation.

use super::{DiscretePlant, DynamicPlant, PlantError};
use nalgebra::{DMatrix, DVector};
use std::fmt;

/// A model that cannot be simulated as asked.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelError {
    /// A coefficient, gain or time is NaN or infinite.
    NonFinite(&'static str),
    /// The leading coefficient of the denominator is zero.
    ZeroLeadingCoefficient,
    /// The numerator is zero: no input reaches the output.
    ZeroGain,
    /// The numerator's degree is not below the denominator's. A biproper
    /// plant has a direct feedthrough, which sampled control with no delay
    /// turns into an algebraic loop.
    NotStrictlyProper,
    /// A damping, lag or dead time is negative.
    Negative(&'static str),
    /// A time constant or natural frequency is zero or negative.
    NotPositive(&'static str),
    /// `Δt ≤ 0`.
    NonPositiveSampleTime,
    /// More poles than the host discretises accurately.
    OrderTooHigh {
        /// The model's order.
        order: usize,
    },
    /// The dead time is more samples than the host simulates.
    DelayTooLong {
        /// `θ/Δt`.
        samples: f64,
    },
    /// The poles are so far out for the sample time that the exact
    /// discretisation (a matrix exponential) would overflow.
    TooStiff {
        /// The largest entry of the state matrix times `Δt`.
        scale: f64,
    },
    /// The discrete model does not fit the fixed-size plant.
    Plant(PlantError),
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite(what) => write!(f, "{what} must be a finite number"),
            Self::ZeroLeadingCoefficient => {
                f.write_str("the denominator's leading coefficient is zero")
            }
            Self::ZeroGain => f.write_str("the numerator is zero: the input never reaches y"),
            Self::NotStrictlyProper => {
                f.write_str("the model must be strictly proper (deg num < deg den)")
            }
            Self::Negative(what) => write!(f, "{what} must not be negative"),
            Self::NotPositive(what) => write!(f, "{what} must be positive"),
            Self::NonPositiveSampleTime => f.write_str("sample time must be > 0"),
            Self::OrderTooHigh { order } => write!(
                f,
                "order {order} is above the {MAX_ORDER} the discretisation supports"
            ),
            Self::DelayTooLong { samples } => write!(
                f,
                "dead time of {samples} samples is above the {MAX_DELAY_SAMPLES} simulated"
            ),
            Self::TooStiff { scale } => write!(
                f,
                "the denominator's coefficients span {scale:.1e} per sample: too wide to discretise \
                 (above {MAX_STIFFNESS:.0e}); rescale the time unit or drop the negligible terms"
            ),
            Self::Plant(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ModelError {}

fn positive(value: f64, what: &'static str) -> Result<(), ModelError> {
    if !value.is_finite() {
        return Err(ModelError::NonFinite(what));
    }
    if value <= 0.0 {
        return Err(ModelError::NotPositive(what));
    }
    Ok(())
}

impl From<PlantError> for ModelError {
    fn from(e: PlantError) -> Self {
        Self::Plant(e)
    }
}

/// Highest order [`PlantModel::rational`] accepts: the controllable
/// canonical form loses accuracy beyond it.
pub const MAX_ORDER: usize = 16;

/// Longest dead time the host simulates, in samples (a 2²⁰-slot ring).
pub const MAX_DELAY_SAMPLES: usize = 1 << 20;

/// The largest entry of the continuous state matrix times `Δt` that the
/// exact discretisation takes: its 13th power stays finite in f64 (a pole a
/// thousand billion times faster than the sample rate is still accepted).
pub const MAX_STIFFNESS: f64 = 1e20;

/// `G(s) = num(s)/den(s) · e^(−θ s)`, coefficients in descending powers of
/// `s`.
///
/// ```
/// use sim::PlantModel;
/// let lag = PlantModel::rational(&[2.0], &[10.0, 1.0], 3.2)?;
/// assert_eq!(lag, PlantModel::fopdt(2.0, 10.0, 3.2)?);
/// assert!(PlantModel::rational(&[1.0, 0.0], &[1.0, 1.0], 0.0).is_err()); // biproper
/// # Ok::<(), sim::ModelError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct PlantModel {
    num: Vec<f64>,
    den: Vec<f64>,
    dead_time: f64,
}

/// Iterations of the Schur decomposition allowed per pole: far more than
/// a well-posed polynomial takes (a few per root).
const MAX_SCHUR_SWEEPS_PER_POLE: usize = 100;

impl PlantModel {
    /// FOPDT `K e^(−θ s) / (τ s + 1)`.
    ///
    /// # Errors
    /// Non-finite values, `τ ≤ 0`, `θ < 0`.
    pub fn fopdt(gain: f64, time_constant: f64, dead_time: f64) -> Result<Self, ModelError> {
        positive(time_constant, "time constant")?;
        Self::rational(&[gain], &[time_constant, 1.0], dead_time)
    }

    /// SOPDT with two real lags, `K e^(−θ s) / ((τ1 s + 1)(τ2 s + 1))`.
    ///
    /// ```
    /// let m = sim::PlantModel::sopdt(0.3, 5.0, 5.0, 10.0)?;
    /// assert_eq!(m.denominator(), &[25.0, 10.0, 1.0]);
    /// # Ok::<(), sim::ModelError>(())
    /// ```
    ///
    /// # Errors
    /// Non-finite values, a time constant ≤ 0, `θ < 0`.
    pub fn sopdt(gain: f64, tau1: f64, tau2: f64, dead_time: f64) -> Result<Self, ModelError> {
        positive(tau1, "time constant")?;
        positive(tau2, "time constant")?;
        Self::rational(&[gain], &[tau1 * tau2, tau1 + tau2, 1.0], dead_time)
    }

    /// SOPDT from its natural frequency and damping,
    /// `K ω² e^(−θ s) / (s² + 2ζω s + ω²)`, as `K/(s²/ω² + 2ζ s/ω + 1)`.
    ///
    /// # Errors
    /// Non-finite values, `ω ≤ 0`, `ζ < 0`, `θ < 0`.
    pub fn oscillatory(
        gain: f64,
        omega: f64,
        zeta: f64,
        dead_time: f64,
    ) -> Result<Self, ModelError> {
        positive(omega, "natural frequency")?;
        if !(zeta.is_finite() && zeta >= 0.0) {
            return Err(ModelError::Negative("damping"));
        }
        Self::rational(
            &[gain],
            &[1.0 / (omega * omega), 2.0 * zeta / omega, 1.0],
            dead_time,
        )
    }

    /// Integrating with a lag, `K e^(−θ s) / (s (τ s + 1))`; `τ = 0` is the
    /// pure integrator `K e^(−θ s)/s`.
    ///
    /// # Errors
    /// Non-finite values, `τ < 0`, `θ < 0`.
    pub fn integrating(gain: f64, lag: f64, dead_time: f64) -> Result<Self, ModelError> {
        if !lag.is_finite() {
            return Err(ModelError::NonFinite("lag"));
        }
        if lag < 0.0 {
            return Err(ModelError::Negative("lag"));
        }
        if lag == 0.0 {
            Self::rational(&[gain], &[1.0, 0.0], dead_time)
        } else {
            Self::rational(&[gain], &[lag, 1.0, 0.0], dead_time)
        }
    }

    /// A general strictly proper rational model with dead time. An unstable
    /// denominator is allowed.
    ///
    /// # Errors
    /// [`ModelError`] naming what is wrong.
    pub fn rational(num: &[f64], den: &[f64], dead_time: f64) -> Result<Self, ModelError> {
        if !num.iter().all(|v| v.is_finite()) {
            return Err(ModelError::NonFinite("numerator coefficient"));
        }
        if !den.iter().all(|v| v.is_finite()) {
            return Err(ModelError::NonFinite("denominator coefficient"));
        }
        if !dead_time.is_finite() {
            return Err(ModelError::NonFinite("dead time"));
        }
        if dead_time < 0.0 {
            return Err(ModelError::Negative("dead time"));
        }
        if matches!(den.first(), None | Some(&0.0)) {
            return Err(ModelError::ZeroLeadingCoefficient);
        }
        // Leading zeros of the numerator do not raise its degree.
        let first_nonzero = num.iter().position(|&v| v != 0.0).unwrap_or(num.len());
        let num = num[first_nonzero..].to_vec();
        if num.len() >= den.len() {
            return Err(ModelError::NotStrictlyProper);
        }
        if num.is_empty() || num.iter().all(|&v| v == 0.0) {
            return Err(ModelError::ZeroGain);
        }
        if den.len() - 1 > MAX_ORDER {
            return Err(ModelError::OrderTooHigh {
                order: den.len() - 1,
            });
        }
        Ok(Self {
            num,
            den: den.to_vec(),
            dead_time,
        })
    }

    /// The same model with its numerator scaled so that the static gain is
    /// multiplied by `factor` (SEMANTICS §8 changes `K` only).
    ///
    /// # Errors
    /// A non-finite factor.
    pub fn with_gain_factor(&self, factor: f64) -> Result<Self, ModelError> {
        if !factor.is_finite() {
            return Err(ModelError::NonFinite("gain factor"));
        }
        let mut scaled = self.clone();
        scaled.num.iter_mut().for_each(|v| *v *= factor);
        Ok(scaled)
    }

    /// The same model with its low-frequency gain (`G(0)`, or the velocity
    /// gain `s^k G(s)|₀` of a plant with `k` integrators) set to `gain`.
    ///
    /// ```
    /// let m = sim::PlantModel::paper().with_gain(0.5)?;
    /// assert_eq!(m.numerator(), &[0.5]);
    /// # Ok::<(), sim::ModelError>(())
    /// ```
    ///
    /// # Errors
    /// A non-finite or zero gain, or a plant with a zero at `s = 0`.
    pub fn with_gain(&self, gain: f64) -> Result<Self, ModelError> {
        if !gain.is_finite() {
            return Err(ModelError::NonFinite("plant gain"));
        }
        if gain == 0.0 {
            return Err(ModelError::ZeroGain);
        }
        let current = self.without_integrators().static_gain();
        if !(current.is_finite() && current != 0.0) {
            return Err(ModelError::ZeroGain);
        }
        let mut scaled = self.clone();
        scaled.num.iter_mut().for_each(|v| *v = *v / current * gain);
        Ok(scaled)
    }

    /// Numerator coefficients, descending powers of `s`.
    pub fn numerator(&self) -> &[f64] {
        &self.num
    }

    /// Denominator coefficients, descending powers of `s`.
    pub fn denominator(&self) -> &[f64] {
        &self.den
    }

    /// Dead time `θ` in seconds.
    pub fn dead_time(&self) -> f64 {
        self.dead_time
    }

    /// Order (degree of the denominator).
    pub fn order(&self) -> usize {
        self.den.len().saturating_sub(1)
    }

    /// Static gain `G(0)`; infinite for a plant with a pole at `s = 0`.
    pub fn static_gain(&self) -> f64 {
        self.num.last().copied().unwrap_or(0.0) / self.den.last().copied().unwrap_or(0.0)
    }

    /// Poles at `s = 0` (trailing zeros of the denominator).
    pub fn integrators(&self) -> usize {
        self.den.iter().rev().take_while(|&&v| v == 0.0).count()
    }

    /// The model without its poles at `s = 0`: `s^k·G(s)`, whose static gain
    /// is the integrating plant's velocity gain.
    pub fn without_integrators(&self) -> Self {
        let k = self.integrators();
        Self {
            den: self.den[..self.den.len() - k].to_vec(),
            ..self.clone()
        }
    }

    /// Sign of the low-frequency gain: of `G(0)`, or of `s^k G(s)` at
    /// `s = 0` for a plant with `k` integrators. `+1` or `−1`.
    pub fn low_frequency_sign(&self) -> f64 {
        let lowest_den = self.den.iter().rev().find(|&&v| v != 0.0).copied();
        let lowest_num = self.num.iter().rev().find(|&&v| v != 0.0).copied();
        match (lowest_num, lowest_den) {
            (Some(n), Some(d)) if n * d < 0.0 => -1.0,
            _ => 1.0,
        }
    }

    /// Poles (roots of the denominator), from its companion matrix: the
    /// factors `s` first (exact zeros), the rest by a Schur decomposition
    /// of bounded iterations. Roots it cannot find are NaN, which every
    /// stability test counts as unstable. (nalgebra's `complex_eigenvalues`
    /// iterates without bound: `1/s³` and `1/(s⁴ + 1)` never returned.)
    pub fn poles(&self) -> Vec<nalgebra::Complex<f64>> {
        let zero = nalgebra::Complex::new(0.0, 0.0);
        let unknown = nalgebra::Complex::new(f64::NAN, f64::NAN);
        let integrators = self.den.iter().rev().take_while(|&&c| c == 0.0).count();
        let den = &self.den[..self.den.len() - integrators];
        let mut poles = vec![zero; integrators];
        let n = den.len().saturating_sub(1);
        if n == 0 {
            return poles;
        }
        let lead = den[0];
        let mut companion = DMatrix::<f64>::zeros(n, n);
        for i in 1..n {
            companion[(i, i - 1)] = 1.0;
        }
        for i in 0..n {
            // den[n − i] is the coefficient of s^i.
            companion[(i, n - 1)] = -den[n - i] / lead;
        }
        if !companion.iter().all(|c| c.is_finite()) {
            poles.extend(std::iter::repeat_n(unknown, n));
            return poles;
        }
        match companion.try_schur(f64::EPSILON, MAX_SCHUR_SWEEPS_PER_POLE * n) {
            Some(schur) => poles.extend(schur.complex_eigenvalues().iter().copied()),
            None => poles.extend(std::iter::repeat_n(unknown, n)),
        }
        poles
    }

    /// Whether every pole lies in the open left half-plane, apart from
    /// poles at exactly `s = 0` (integrators).
    pub fn is_open_loop_stable(&self) -> bool {
        self.without_integrators()
            .poles()
            .iter()
            .all(|p| p.re < 0.0)
    }

    /// Exact zero-order-hold discretisation at `Δt`: the matrix exponential
    /// of the augmented `[[A, B], [0, 0]]·Δt` of the controllable canonical
    /// realisation, and the dead time as input delay.
    ///
    /// A dead time `θ = (d + f)·Δt` with `0 < f < 1` is exact too (the
    /// modified z-transform): within a sample the held input switches from
    /// `u_{n−d−1}` to `u_{n−d}` at `f·Δt`, so `x_{n+1} = Φ x_n + Γ₁ u_{n−d−1}
    /// + Γ₀ u_{n−d}` with `Γ₀ = ∫₀^{(1−f)Δt} e^{As} ds B` and
    /// `Γ₁ = e^{A(1−f)Δt} ∫₀^{fΔt} e^{As} ds B`. The earlier input is kept as
    /// one more state, so the result is again `x⁺ = A x + B u_{n−d}`,
    /// `y = C x`, one order higher.
    ///
    /// # Errors
    /// [`ModelError::NonPositiveSampleTime`], [`ModelError::DelayTooLong`].
    ///
    /// ```
    /// use sim::PlantModel;
    /// // First order: a = e^(−Δt/τ), b = K(1 − a).
    /// let d = PlantModel::fopdt(2.0, 5.0, 3.0)?.discretize(1.0)?;
    /// let a = (-1.0f64 / 5.0).exp();
    /// assert!((d.a()[(0, 0)] - a).abs() < 1e-12);
    /// assert!((d.b()[0] * d.c()[0] - 2.0 * (1.0 - a)).abs() < 1e-12);
    /// assert_eq!(d.delay(), 3);
    /// // 2.5 samples of dead time: two samples of delay and one more state.
    /// let half = PlantModel::fopdt(2.0, 5.0, 2.5)?.discretize(1.0)?;
    /// assert_eq!((half.delay(), half.order()), (2, 2));
    /// # Ok::<(), sim::ModelError>(())
    /// ```
    pub fn discretize(&self, sample_time: f64) -> Result<DiscreteModel, ModelError> {
        if !(sample_time.is_finite() && sample_time > 0.0) {
            return Err(ModelError::NonPositiveSampleTime);
        }
        let samples = self.dead_time / sample_time;
        if samples > MAX_DELAY_SAMPLES as f64 {
            return Err(ModelError::DelayTooLong { samples });
        }
        // A delay within rounding of a whole number of samples is whole.
        let whole = samples.round();
        let (delay, fraction) = if (samples - whole).abs() <= 1e-9 * samples.max(1.0) {
            (whole, 0.0)
        } else {
            (samples.floor(), samples - samples.floor())
        };
        let n = self.order();
        let lead = self.den[0];
        // Monic denominator s^n + d_{n−1} s^{n−1} + … + d_0.
        let den: Vec<f64> = self.den.iter().map(|v| v / lead).collect();
        let mut augmented = DMatrix::<f64>::zeros(n + 1, n + 1);
        for i in 0..n.saturating_sub(1) {
            augmented[(i, i + 1)] = 1.0;
        }
        for j in 0..n {
            augmented[(n - 1, j)] = -den[n - j];
        }
        augmented[(n - 1, n)] = 1.0;
        // The exponential's scaling and squaring takes powers up to the
        // 13th: beyond this scale they overflow, and nalgebra's squaring
        // count with them (found by fuzzing the loop file: it never ended).
        let scale = augmented.amax() * sample_time;
        if scale.is_nan() || scale > MAX_STIFFNESS {
            return Err(ModelError::TooStiff { scale });
        }
        // C of the canonical form: numerator coefficients, ascending powers.
        let mut c = DVector::<f64>::zeros(n);
        for (k, value) in self.num.iter().rev().enumerate() {
            c[k] = value / lead;
        }
        let hold = |h: f64| {
            let m = (&augmented * h).exp();
            let phi = m.view((0, 0), (n, n)).into_owned();
            let gamma: DVector<f64> = m.view((0, n), (n, 1)).column(0).into_owned();
            (phi, gamma)
        };
        let (a, b, c) = if fraction == 0.0 {
            let (phi, gamma) = hold(sample_time);
            (phi, gamma, c)
        } else {
            let (phi_late, gamma_late) = hold((1.0 - fraction) * sample_time);
            let (_, gamma_early) = hold(fraction * sample_time);
            let (phi, _) = hold(sample_time);
            let gamma_old = &phi_late * gamma_early;
            let mut a = DMatrix::<f64>::zeros(n + 1, n + 1);
            a.view_mut((0, 0), (n, n)).copy_from(&phi);
            a.view_mut((0, n), (n, 1)).copy_from(&gamma_old);
            let mut b = DVector::<f64>::zeros(n + 1);
            b.rows_mut(0, n).copy_from(&gamma_late);
            b[n] = 1.0;
            let mut c_extended = DVector::<f64>::zeros(n + 1);
            c_extended.rows_mut(0, n).copy_from(&c);
            (a, b, c_extended)
        };
        Ok(DiscreteModel {
            a,
            b,
            c,
            delay: delay as usize,
            sample_time,
        })
    }
}

/// `x_{n+1} = A x_n + B u_{n−d}`, `y_n = C x_n` in f64, as discretised.
#[derive(Clone, Debug, PartialEq)]
pub struct DiscreteModel {
    a: DMatrix<f64>,
    b: DVector<f64>,
    c: DVector<f64>,
    delay: usize,
    sample_time: f64,
}

impl DiscreteModel {
    /// `A`.
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }

    /// `B`.
    pub fn b(&self) -> &DVector<f64> {
        &self.b
    }

    /// `C` (as a column).
    pub fn c(&self) -> &DVector<f64> {
        &self.c
    }

    /// Input delay `d` in samples.
    pub fn delay(&self) -> usize {
        self.delay
    }

    /// Sample time `Δt`.
    pub fn sample_time(&self) -> f64 {
        self.sample_time
    }

    /// Order of the discrete model.
    pub fn order(&self) -> usize {
        self.b.len()
    }

    /// The model of `−G`: what a reverse-acting controller, which sees
    /// `−y`, controls.
    pub fn negated(&self) -> Self {
        Self {
            c: -&self.c,
            ..self.clone()
        }
    }

    /// The host's f32 stepping plant: any order, any delay.
    ///
    /// # Errors
    /// [`PlantError::NonFinite`] when a coefficient overflows f32.
    pub fn dynamic_plant(&self) -> Result<DynamicPlant, PlantError> {
        let n = self.order();
        let a = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| self.a[(i, j)] as f32)
            .collect();
        let to_f32 = |v: &DVector<f64>| v.iter().map(|&x| x as f32).collect();
        DynamicPlant::new(a, to_f32(&self.b), to_f32(&self.c), self.delay)
    }

    /// The f32 stepping plant, padded to order `N`.
    ///
    /// # Errors
    /// [`PlantError::OrderTooHigh`], [`PlantError::DelayTooLong`],
    /// [`PlantError::NonFinite`].
    pub fn plant<const N: usize, const D: usize>(&self) -> Result<DiscretePlant<N, D>, PlantError> {
        let n = self.order();
        if n > N {
            return Err(PlantError::OrderTooHigh {
                order: n,
                capacity: N,
            });
        }
        let mut a = [[0.0f32; N]; N];
        let mut b = [0.0f32; N];
        let mut c = [0.0f32; N];
        for (i, row) in a.iter_mut().enumerate().take(n) {
            for (j, value) in row.iter_mut().enumerate().take(n) {
                *value = self.a[(i, j)] as f32;
            }
            b[i] = self.b[i] as f32;
            c[i] = self.c[i] as f32;
        }
        DiscretePlant::new(a, b, c, self.delay)
    }

    /// The pulse transfer function without the delay, `B(z)/A(z)`, as
    /// coefficient vectors in *ascending* powers of `z`, by the
    /// Faddeev–LeVerrier recursion: `A(z) = det(zI − A)`,
    /// `B(z) = C adj(zI − A) B`.
    pub fn pulse_transfer(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.order();
        let identity = DMatrix::<f64>::identity(n, n);
        let mut den = vec![0.0; n + 1];
        den[n] = 1.0;
        let mut num = vec![0.0; n.max(1)];
        let mut m = DMatrix::<f64>::zeros(n, n);
        for k in 1..=n {
            m = &self.a * &m + &identity * den[n + 1 - k];
            // adj(zI − A) = Σ_k M_k z^(n−k)
            num[n - k] = self.c.dot(&(&m * &self.b));
            den[n - k] = -(&self.a * &m).trace() / k as f64;
        }
        (num, den)
    }
}
