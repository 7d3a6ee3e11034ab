//! Continuous plant models with dead time, and their exact ZOH
//! discretisation.

use super::{DiscretePlant, PlantError};
use nalgebra::{DMatrix, DVector};
use std::fmt;

/// A model that cannot be simulated as asked.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelError {
    /// A coefficient, gain or time is NaN or infinite.
    NonFinite(&'static str),
    /// The leading coefficient of the denominator is zero.
    ZeroLeadingCoefficient,
    /// The numerator's degree is not below the denominator's. A biproper
    /// plant has a direct feedthrough, which sampled control with no delay
    /// turns into an algebraic loop.
    NotStrictlyProper,
    /// A time constant or dead time is negative.
    Negative(&'static str),
    /// `Δt ≤ 0`.
    NonPositiveSampleTime,
    /// `θ/Δt` is not a whole number of samples.
    FractionalDelay {
        /// `θ/Δt`.
        samples: f64,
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
            Self::NotStrictlyProper => {
                f.write_str("the model must be strictly proper (deg num < deg den)")
            }
            Self::Negative(what) => write!(f, "{what} must not be negative"),
            Self::NonPositiveSampleTime => f.write_str("sample time must be > 0"),
            Self::FractionalDelay { samples } => write!(
                f,
                "dead time is {samples} samples; it must be a whole number of samples \
                 (fractional delays are not modelled)"
            ),
            Self::Plant(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ModelError {}

impl From<PlantError> for ModelError {
    fn from(e: PlantError) -> Self {
        Self::Plant(e)
    }
}

/// `G(s) = num(s)/den(s) · e^(−θ s)`, coefficients in descending powers of
/// `s`.
///
/// ```
/// use sim::PlantModel;
/// let paper = PlantModel::paper();
/// assert_eq!(paper, PlantModel::sopdt(0.3, 25.0, 10.0, 10.0)?);
/// assert!(PlantModel::rational(&[1.0, 0.0], &[1.0, 1.0], 0.0).is_err()); // biproper
/// # Ok::<(), sim::ModelError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct PlantModel {
    num: Vec<f64>,
    den: Vec<f64>,
    dead_time: f64,
}

impl PlantModel {
    /// The paper's plant: `0.3 e^(−10 s) / (25 s² + 10 s + 1)`.
    pub fn paper() -> Self {
        Self {
            num: vec![0.3],
            den: vec![25.0, 10.0, 1.0],
            dead_time: 10.0,
        }
    }

    /// SOPDT `K e^(−θ s) / (a2 s² + a1 s + 1)`.
    ///
    /// # Errors
    /// Non-finite values, `a2 = 0`, `θ < 0`.
    pub fn sopdt(gain: f64, a2: f64, a1: f64, dead_time: f64) -> Result<Self, ModelError> {
        Self::rational(&[gain], &[a2, a1, 1.0], dead_time)
    }

    /// FOPDT `K e^(−θ s) / (τ s + 1)`.
    ///
    /// # Errors
    /// Non-finite values, `τ ≤ 0`, `θ < 0`.
    pub fn fopdt(gain: f64, tau: f64, dead_time: f64) -> Result<Self, ModelError> {
        if tau < 0.0 {
            return Err(ModelError::Negative("time constant"));
        }
        Self::rational(&[gain], &[tau, 1.0], dead_time)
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
        Ok(Self {
            num,
            den: den.to_vec(),
            dead_time,
        })
    }

    /// The same model with its numerator scaled so that the static gain is
    /// multiplied by `factor` (SPEC §8.5 changes `K` only).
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

    /// Exact zero-order-hold discretisation at `Δt`: the matrix exponential
    /// of the augmented `[[A, B], [0, 0]]·Δt` of the controllable canonical
    /// realisation, and `d = θ/Δt` samples of input delay.
    ///
    /// # Errors
    /// [`ModelError::NonPositiveSampleTime`], [`ModelError::FractionalDelay`].
    ///
    /// ```
    /// use sim::PlantModel;
    /// // First order: a = e^(−Δt/τ), b = K(1 − a).
    /// let d = PlantModel::fopdt(2.0, 5.0, 3.0)?.discretize(1.0)?;
    /// let a = (-1.0f64 / 5.0).exp();
    /// assert!((d.a()[(0, 0)] - a).abs() < 1e-12);
    /// assert!((d.b()[0] * d.c()[0] - 2.0 * (1.0 - a)).abs() < 1e-12);
    /// assert_eq!(d.delay(), 3);
    /// # Ok::<(), sim::ModelError>(())
    /// ```
    pub fn discretize(&self, sample_time: f64) -> Result<DiscreteModel, ModelError> {
        if !(sample_time.is_finite() && sample_time > 0.0) {
            return Err(ModelError::NonPositiveSampleTime);
        }
        let samples = self.dead_time / sample_time;
        let delay = samples.round();
        if (samples - delay).abs() > 1e-9 * samples.max(1.0) {
            return Err(ModelError::FractionalDelay { samples });
        }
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
        let m = (augmented * sample_time).exp();
        // C of the canonical form: numerator coefficients, ascending powers.
        let mut c = DVector::<f64>::zeros(n);
        for (k, value) in self.num.iter().rev().enumerate() {
            c[k] = value / lead;
        }
        Ok(DiscreteModel {
            a: m.view((0, 0), (n, n)).into_owned(),
            b: m.view((0, n), (n, 1)).column(0).into_owned(),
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
