//! Everything about a PID loop that is fixed by the engineer, separate from
//! the state that evolves sample by sample ([`crate::Pid`]).

use crate::OutputLimits;
use crate::error::{ConfigError, Param, non_negative};

/// Configuration of one PID loop: output limits, sample time and the
/// optional refinements of SEMANTICS §3 (all off by default). The gains are not
/// part of it: they are what the tuner changes, episode after episode, and
/// live in the controller ([`crate::Pid::set_gains`]).
///
/// A [`crate::Pid`] borrows its configuration, so one configuration serves
/// any number of loops, and every constructor is `const`: a `static`
/// configuration is validated by the compiler and lives in flash.
///
/// ```
/// use pid_core::{OutputLimits, PidConfig};
/// // Evaluated by the compiler: an invalid value is a compile error.
/// static CONFIG: PidConfig = match OutputLimits::new(0.0, 100.0) {
///     Ok(limits) => match PidConfig::new(limits, 1.0) {
///         Ok(config) => config.with_bumpless_gain_change(true),
///         Err(_) => panic!("invalid sample time"),
///     },
///     Err(_) => panic!("invalid output limits"),
/// };
/// assert_eq!(CONFIG.sample_time(), 1.0);
/// assert!(PidConfig::new(CONFIG.limits(), 0.0).is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidConfig {
    limits: OutputLimits,
    sample_time: f32,
    derivative_filter: f32,
    /// `τf/(τf+Δt)`: weight of the previous derivative term (0 = no filter).
    filter_pole: f32,
    bumpless_gain_change: bool,
    fault_output: Option<f32>,
    /// `b` of `P = Kp·(b·r − y)`: only with feature `controller-form`, so
    /// that firmware without it carries neither the field nor the multiply.
    #[cfg(feature = "controller-form")]
    setpoint_weight: f32,
    /// `0` saturated into the limits: the output at rest, kept so that a
    /// reset costs no compares (flash: docs/BENCHMARKS.md).
    rest_output: f32,
}

impl PidConfig {
    /// Builds a configuration with the plain law of SEMANTICS §3: no derivative
    /// filter and an integral that carries over unchanged at a gain change.
    ///
    /// # Errors
    /// [`ConfigError::ZeroSampleTime`], or a non-finite / negative sample time.
    pub const fn new(limits: OutputLimits, sample_time: f32) -> Result<Self, ConfigError> {
        match non_negative(sample_time, Param::SampleTime) {
            Err(e) => Err(e),
            Ok(0.0) => Err(ConfigError::ZeroSampleTime),
            Ok(_) => Ok(Self {
                limits,
                sample_time,
                derivative_filter: 0.0,
                filter_pole: 0.0,
                bumpless_gain_change: false,
                fault_output: None,
                rest_output: limits.saturate(0.0),
                #[cfg(feature = "controller-form")]
                setpoint_weight: 1.0,
            }),
        }
    }

    /// First-order low-pass on the derivative term with time constant
    /// `time_constant` seconds (`0` = no filter).
    ///
    /// # Errors
    /// A non-finite or negative time constant.
    ///
    /// ```
    /// # use pid_core::{OutputLimits, PidConfig};
    /// let c = PidConfig::new(OutputLimits::new(0.0, 1.0)?, 1.0)?;
    /// assert!(c.with_derivative_filter(-1.0).is_err());
    /// assert_eq!(c.with_derivative_filter(2.0)?.derivative_filter(), 2.0);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub const fn with_derivative_filter(mut self, time_constant: f32) -> Result<Self, ConfigError> {
        if let Err(e) = non_negative(time_constant, Param::DerivativeFilter) {
            return Err(e);
        }
        let pole = time_constant / (time_constant + self.sample_time);
        // τf = 1e38 with Δt = 1e38 overflows the sum: ∞/∞.
        if !pole.is_finite() {
            return Err(ConfigError::NonFinite(Param::DerivativeFilter));
        }
        self.derivative_filter = time_constant;
        self.filter_pole = pole;
        Ok(self)
    }

    /// Proportional setpoint weight `b`, `0 ≤ b ≤ 1`: the proportional term
    /// becomes `Kp·(b·r − y)` (SEMANTICS §3), the integral still acts on
    /// `e = r − y`. It changes the response to a setpoint change only — a
    /// smaller `b` overshoots less — and neither the loop's stability nor
    /// its rejection of disturbances: the feedback path is the same. `b = 1`
    /// is the plain law, to the bit (`1·r = r`).
    ///
    /// Feature `controller-form`: without it the law has no `b` at all.
    ///
    /// # Errors
    /// A non-finite `b`, or one outside `[0, 1]`.
    ///
    /// ```
    /// # use pid_core::{OutputLimits, PidConfig};
    /// let c = PidConfig::new(OutputLimits::new(0.0, 1.0)?, 1.0)?;
    /// assert!(c.with_setpoint_weight(1.5).is_err());
    /// assert_eq!(c.with_setpoint_weight(0.5)?.setpoint_weight(), 0.5);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    #[cfg(feature = "controller-form")]
    pub const fn with_setpoint_weight(mut self, weight: f32) -> Result<Self, ConfigError> {
        if let Err(e) = non_negative(weight, Param::SetpointWeight) {
            return Err(e);
        }
        if weight > 1.0 {
            return Err(ConfigError::AboveOne(Param::SetpointWeight));
        }
        self.setpoint_weight = weight;
        Ok(self)
    }

    /// When `true`, a gain change re-initialises the integral so that the
    /// output at the switch instant equals the previous output
    /// (`I = u_{n−1} − P_new − D_new`). When `false` (the default, SEMANTICS §3)
    /// the integral term carries over in output units.
    ///
    /// ```
    /// # use pid_core::{OutputLimits, PidConfig};
    /// let c = PidConfig::new(OutputLimits::new(0.0, 1.0)?, 1.0)?;
    /// assert!(c.with_bumpless_gain_change(true).bumpless_gain_change());
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    #[must_use]
    pub const fn with_bumpless_gain_change(mut self, enabled: bool) -> Self {
        self.bumpless_gain_change = enabled;
        self
    }

    /// Output to apply while the measurement is not finite. `None` (the
    /// default) holds the last output. With a safe output the return to
    /// control after the fault is bumpless from that output.
    ///
    /// # Errors
    /// [`ConfigError::NonFinite`] or [`ConfigError::OutsideLimits`].
    ///
    /// ```
    /// # use pid_core::{OutputLimits, PidConfig};
    /// let c = PidConfig::new(OutputLimits::new(0.0, 1.0)?, 1.0)?;
    /// assert!(c.with_fault_output(Some(2.0)).is_err());
    /// assert_eq!(c.with_fault_output(Some(0.0))?.fault_output(), Some(0.0));
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub const fn with_fault_output(mut self, output: Option<f32>) -> Result<Self, ConfigError> {
        if let Some(value) = output {
            if !value.is_finite() {
                return Err(ConfigError::NonFinite(Param::Output));
            }
            if !self.limits.contains(value) {
                return Err(ConfigError::OutsideLimits(Param::Output));
            }
        }
        self.fault_output = output;
        Ok(self)
    }

    /// The same configuration within other output limits: a device that
    /// runs a host's loop inside its own range (`link-core`'s adopted loop).
    ///
    /// # Errors
    /// [`ConfigError::OutsideLimits`] when the fault output lies outside
    /// `limits`.
    ///
    /// ```
    /// # use pid_core::{OutputLimits, PidConfig};
    /// let c = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?.with_fault_output(Some(0.0))?;
    /// let narrow = c.with_limits(OutputLimits::new(0.0, 60.0)?)?;
    /// assert_eq!((narrow.limits().max(), narrow.fault_output()), (60.0, Some(0.0)));
    /// assert!(c.with_limits(OutputLimits::new(10.0, 60.0)?).is_err());
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub const fn with_limits(mut self, limits: OutputLimits) -> Result<Self, ConfigError> {
        if let Some(value) = self.fault_output
            && !limits.contains(value)
        {
            return Err(ConfigError::OutsideLimits(Param::Output));
        }
        self.limits = limits;
        self.rest_output = limits.saturate(0.0);
        Ok(self)
    }

    /// The output limits.
    pub const fn limits(&self) -> OutputLimits {
        self.limits
    }

    /// The output at rest: `0` saturated into the limits.
    pub(crate) const fn rest_output(&self) -> f32 {
        self.rest_output
    }

    /// Sample time `Δt` in seconds.
    pub const fn sample_time(&self) -> f32 {
        self.sample_time
    }

    /// Derivative filter time constant in seconds (`0` = off).
    pub const fn derivative_filter(&self) -> f32 {
        self.derivative_filter
    }

    /// `τf/(τf+Δt)`, the derivative filter's pole (`0` = no filter).
    pub(crate) const fn filter_pole(&self) -> f32 {
        self.filter_pole
    }

    /// The proportional setpoint weight `b` (1 without feature
    /// `controller-form`).
    #[inline(always)]
    pub const fn setpoint_weight(&self) -> f32 {
        #[cfg(feature = "controller-form")]
        {
            self.setpoint_weight
        }
        #[cfg(not(feature = "controller-form"))]
        {
            1.0
        }
    }

    /// Whether a gain change is bumpless.
    pub const fn bumpless_gain_change(&self) -> bool {
        self.bumpless_gain_change
    }

    /// Output applied during a measurement fault (`None` = hold the last).
    pub const fn fault_output(&self) -> Option<f32> {
        self.fault_output
    }
}
