//! Everything about a PID loop that is fixed by the engineer, separate from
//! the state that evolves sample by sample ([`crate::Pid`]).

use crate::error::{ConfigError, Param, non_negative};
use crate::{Gains, OutputLimits};

/// Configuration of one PID loop: gains, output limits, sample time and the
/// optional refinements of SPEC §3 (all off by default).
///
/// ```
/// use pid_core::{Gains, OutputLimits, PidConfig};
/// let config = PidConfig::new(
///     Gains::new(4.56, 8.85, 5.90)?,
///     OutputLimits::new(0.0, 100.0)?,
///     1.0,
/// )?
/// .with_derivative_filter(0.5)?
/// .with_bumpless_gain_change(true);
/// assert_eq!(config.sample_time(), 1.0);
/// assert!(PidConfig::new(config.gains(), config.limits(), 0.0).is_err());
/// # Ok::<(), pid_core::ConfigError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidConfig {
    gains: Gains,
    limits: OutputLimits,
    sample_time: f32,
    derivative_filter: f32,
    bumpless_gain_change: bool,
    fault_output: Option<f32>,
}

impl PidConfig {
    /// Builds a configuration with the plain law of SPEC §3: no derivative
    /// filter and an integral that carries over unchanged at a gain change.
    ///
    /// # Errors
    /// [`ConfigError::ZeroSampleTime`], or a non-finite / negative sample time.
    pub fn new(gains: Gains, limits: OutputLimits, sample_time: f32) -> Result<Self, ConfigError> {
        if non_negative(sample_time, Param::SampleTime)? == 0.0 {
            return Err(ConfigError::ZeroSampleTime);
        }
        Ok(Self {
            gains,
            limits,
            sample_time,
            derivative_filter: 0.0,
            bumpless_gain_change: false,
            fault_output: None,
        })
    }

    /// First-order low-pass on the derivative term with time constant
    /// `time_constant` seconds (`0` = no filter).
    ///
    /// # Errors
    /// A non-finite or negative time constant.
    ///
    /// ```
    /// # use pid_core::{Gains, OutputLimits, PidConfig};
    /// let c = PidConfig::new(Gains::new(1.0, 0.0, 1.0)?, OutputLimits::new(0.0, 1.0)?, 1.0)?;
    /// assert!(c.with_derivative_filter(-1.0).is_err());
    /// assert_eq!(c.with_derivative_filter(2.0)?.derivative_filter(), 2.0);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub fn with_derivative_filter(mut self, time_constant: f32) -> Result<Self, ConfigError> {
        self.derivative_filter = non_negative(time_constant, Param::DerivativeFilter)?;
        Ok(self)
    }

    /// When `true`, a gain change re-initialises the integral so that the
    /// output at the switch instant equals the previous output
    /// (`I = u_{n−1} − P_new − D_new`). When `false` (the default, SPEC §3)
    /// the integral term carries over in output units.
    ///
    /// ```
    /// # use pid_core::{Gains, OutputLimits, PidConfig};
    /// let c = PidConfig::new(Gains::new(1.0, 0.0, 1.0)?, OutputLimits::new(0.0, 1.0)?, 1.0)?;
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
    /// # use pid_core::{Gains, OutputLimits, PidConfig};
    /// let c = PidConfig::new(Gains::new(1.0, 0.0, 1.0)?, OutputLimits::new(0.0, 1.0)?, 1.0)?;
    /// assert!(c.with_fault_output(Some(2.0)).is_err());
    /// assert_eq!(c.with_fault_output(Some(0.0))?.fault_output(), Some(0.0));
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub fn with_fault_output(mut self, output: Option<f32>) -> Result<Self, ConfigError> {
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

    /// Replaces the gains, keeping everything else.
    ///
    /// ```
    /// # use pid_core::{Gains, OutputLimits, PidConfig};
    /// let c = PidConfig::new(Gains::new(1.0, 0.0, 1.0)?, OutputLimits::new(0.0, 1.0)?, 1.0)?;
    /// let g = Gains::new(2.0, 3.0, 0.0)?;
    /// assert_eq!(c.with_gains(g).gains(), g);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    #[must_use]
    pub const fn with_gains(mut self, gains: Gains) -> Self {
        self.gains = gains;
        self
    }

    /// The gains.
    pub const fn gains(&self) -> Gains {
        self.gains
    }

    /// The output limits.
    pub const fn limits(&self) -> OutputLimits {
        self.limits
    }

    /// Sample time `Δt` in seconds.
    pub const fn sample_time(&self) -> f32 {
        self.sample_time
    }

    /// Derivative filter time constant in seconds (`0` = off).
    pub const fn derivative_filter(&self) -> f32 {
        self.derivative_filter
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
