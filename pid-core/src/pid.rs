//! The PID state machine: one call per sample.

use crate::error::{ConfigError, Param};
use crate::{Gains, PidConfig};

/// Who sets the output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The control law computes the output.
    Automatic,
    /// The output is set by hand; the controller tracks the measurement so
    /// that the return to [`Mode::Automatic`] is bumpless.
    Manual,
}

/// The measurement or setpoint of a sample was NaN or infinite (or the law
/// overflowed `f32`). Nothing of that sample entered the controller's state.
/// Apply [`MeasurementFault::output`]: the held last output, or the
/// configured safe output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasurementFault {
    /// The output to apply during the fault; always finite and within limits.
    pub output: f32,
}

impl core::fmt::Display for MeasurementFault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "non-finite measurement; output held at {}", self.output)
    }
}

impl core::error::Error for MeasurementFault {}

/// Coefficients of the discrete law derived from [`Gains`] and `Δt`, kept so
/// that an update costs multiplications only.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Coefficients {
    kp: f32,
    /// `Kp·Δt/τI`, 0 when `τI = 0`.
    ki: f32,
    /// `Kp·τD/Δt`.
    kd: f32,
}

impl Coefficients {
    fn new(gains: Gains, sample_time: f32) -> Result<Self, ConfigError> {
        let kp = gains.kp();
        let ki = if gains.ti() == 0.0 {
            0.0
        } else {
            kp * sample_time / gains.ti()
        };
        let kd = kp * gains.td() / sample_time;
        // Valid gains can still overflow here (τI = 1e-40, τD = 1e38).
        if !ki.is_finite() {
            return Err(ConfigError::NonFinite(Param::Ti));
        }
        if !kd.is_finite() {
            return Err(ConfigError::NonFinite(Param::Td));
        }
        Ok(Self { kp, ki, kd })
    }
}

/// Discrete position-form PID of SPEC §3 (paper eq. 1–3).
///
/// - derivative on measurement, `y_{−1} = y_0` (no kick, first `D = 0`);
/// - the integral `I` kept in output units, so a gain change leaves the
///   integral contribution continuous;
/// - sign-aware conditional integration: while the output would saturate,
///   the integral does not move further into saturation but may move out;
/// - NaN / ±∞ never enter the state ([`MeasurementFault`]).
///
/// ```
/// use pid_core::{Gains, OutputLimits, Pid, PidConfig};
/// let config = PidConfig::new(
///     Gains::new(2.0, 4.0, 0.0)?,
///     OutputLimits::new(0.0, 100.0)?,
///     1.0,
/// )?;
/// let mut pid = Pid::new(config)?;
/// // e = 1: P = 2, I = Kp·Δt/τI·e = 0.5
/// assert_eq!(pid.update(1.0, 0.0), Ok(2.5));
/// assert_eq!(pid.integral(), 0.5);
/// # Ok::<(), pid_core::ConfigError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Pid {
    config: PidConfig,
    coefficients: Coefficients,
    /// `τf/(τf+Δt)`: weight of the previous derivative term (0 = no filter).
    filter_pole: f32,
    integral: f32,
    previous_measurement: f32,
    previous_derivative: f32,
    output: f32,
    mode: Mode,
    /// No previous measurement to differentiate against (start, reset, fault).
    derivative_fresh: bool,
    /// The next automatic sample sets `I` so that the output is unchanged.
    rebase_integral: bool,
}

impl Pid {
    /// A controller at rest: zero integral, output `0` saturated into the
    /// limits, automatic mode.
    ///
    /// # Errors
    /// The gains overflow the discrete coefficients at this sample time.
    pub fn new(config: PidConfig) -> Result<Self, ConfigError> {
        let coefficients = Coefficients::new(config.gains(), config.sample_time())?;
        let filter = config.derivative_filter();
        Ok(Self {
            config,
            coefficients,
            filter_pole: filter / (filter + config.sample_time()),
            integral: 0.0,
            previous_measurement: 0.0,
            previous_derivative: 0.0,
            output: config.limits().clamp(0.0),
            mode: Mode::Automatic,
            derivative_fresh: true,
            rebase_integral: false,
        })
    }

    /// One sample of the control law: returns `u_n` for setpoint `r_n` and
    /// measurement `y_n`, always finite and within the limits.
    ///
    /// # Errors
    /// [`MeasurementFault`] when `setpoint` or `measurement` is not finite
    /// (or the law overflows): the state is left as it was, and the
    /// derivative restarts (`D = 0`) at the next finite sample.
    ///
    /// ```
    /// # use pid_core::{Gains, OutputLimits, Pid, PidConfig};
    /// # let config = PidConfig::new(Gains::new(2.0, 4.0, 0.0)?, OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let mut pid = Pid::new(config)?;
    /// let u = pid.update(1.0, 0.0).unwrap_or_else(|fault| fault.output);
    /// let held = pid.update(1.0, f32::NAN).unwrap_err().output;
    /// assert_eq!(held, u);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    #[inline]
    pub fn update(&mut self, setpoint: f32, measurement: f32) -> Result<f32, MeasurementFault> {
        if !(setpoint.is_finite() && measurement.is_finite()) {
            return Err(self.fault());
        }
        let Coefficients { kp, ki, kd } = self.coefficients;
        let error = setpoint - measurement;
        let change = if self.derivative_fresh {
            0.0
        } else {
            self.previous_measurement - measurement
        };
        let derivative = if self.filter_pole == 0.0 {
            kd * change
        } else {
            self.filter_pole * self.previous_derivative + (1.0 - self.filter_pole) * kd * change
        };
        let proportional = kp * error;
        let (integral, output) = match self.mode {
            Mode::Manual => (self.integral, self.output),
            Mode::Automatic if self.rebase_integral => {
                (self.output - proportional - derivative, self.output)
            }
            Mode::Automatic => {
                let increment = ki * error;
                let limits = self.config.limits();
                let unsaturated = proportional + (self.integral + increment) + derivative;
                if (unsaturated > limits.max() && increment > 0.0)
                    || (unsaturated < limits.min() && increment < 0.0)
                {
                    (self.integral, proportional + self.integral + derivative)
                } else {
                    (self.integral + increment, unsaturated)
                }
            }
        };
        if !(integral.is_finite() && output.is_finite() && derivative.is_finite()) {
            return Err(self.fault());
        }
        self.integral = integral;
        self.previous_measurement = measurement;
        self.previous_derivative = derivative;
        self.derivative_fresh = false;
        if self.mode == Mode::Automatic {
            self.rebase_integral = false;
        }
        self.output = self.config.limits().clamp(output);
        Ok(self.output)
    }

    fn fault(&mut self) -> MeasurementFault {
        self.derivative_fresh = true;
        if let Some(safe) = self.config.fault_output() {
            self.output = safe;
            self.rebase_integral = true;
        }
        MeasurementFault {
            output: self.output,
        }
    }

    /// Switches to new gains. The integral term carries over in output units
    /// (or is re-initialised for a bumpless switch, when configured).
    ///
    /// # Errors
    /// The gains overflow the discrete coefficients; the old gains stay.
    ///
    /// ```
    /// # use pid_core::{Gains, OutputLimits, Pid, PidConfig};
    /// # let config = PidConfig::new(Gains::new(2.0, 4.0, 0.0)?, OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let mut pid = Pid::new(config)?;
    /// pid.update(1.0, 0.0);
    /// let before = pid.integral();
    /// pid.set_gains(Gains::new(5.0, 0.0, 1.0)?)?;
    /// assert_eq!(pid.integral(), before);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub fn set_gains(&mut self, gains: Gains) -> Result<(), ConfigError> {
        self.coefficients = Coefficients::new(gains, self.config.sample_time())?;
        self.config = self.config.with_gains(gains);
        if self.config.bumpless_gain_change() {
            self.rebase_integral = true;
        }
        Ok(())
    }

    /// Hands the output to the operator. The law keeps tracking the
    /// measurement; [`Pid::set_automatic`] returns bumplessly.
    ///
    /// # Errors
    /// `output` is not finite or outside the limits; the mode is unchanged.
    ///
    /// ```
    /// # use pid_core::{Gains, OutputLimits, Pid, PidConfig, Mode};
    /// # let config = PidConfig::new(Gains::new(2.0, 4.0, 0.0)?, OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let mut pid = Pid::new(config)?;
    /// pid.set_manual(40.0)?;
    /// assert_eq!(pid.update(1.0, 0.0), Ok(40.0));
    /// pid.set_automatic();
    /// assert_eq!(pid.update(1.0, 0.0), Ok(40.0)); // no bump
    /// assert_eq!(pid.mode(), Mode::Automatic);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub fn set_manual(&mut self, output: f32) -> Result<(), ConfigError> {
        if !output.is_finite() {
            return Err(ConfigError::NonFinite(Param::Output));
        }
        if !self.config.limits().contains(output) {
            return Err(ConfigError::OutsideLimits(Param::Output));
        }
        self.output = output;
        self.mode = Mode::Manual;
        Ok(())
    }

    /// Returns control to the law; the first automatic sample re-initialises
    /// the integral so that the output continues from the manual value.
    pub fn set_automatic(&mut self) {
        if self.mode == Mode::Manual {
            self.mode = Mode::Automatic;
            self.rebase_integral = true;
        }
    }

    /// Back to rest (as [`Pid::new`]), keeping the configuration.
    ///
    /// ```
    /// # use pid_core::{Gains, OutputLimits, Pid, PidConfig};
    /// # let config = PidConfig::new(Gains::new(2.0, 4.0, 0.0)?, OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let mut pid = Pid::new(config)?;
    /// pid.update(1.0, 0.0);
    /// pid.reset();
    /// assert_eq!(pid.integral(), 0.0);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.previous_measurement = 0.0;
        self.previous_derivative = 0.0;
        self.output = self.config.limits().clamp(0.0);
        self.mode = Mode::Automatic;
        self.derivative_fresh = true;
        self.rebase_integral = false;
    }

    /// The integral term `I`, in output units.
    pub const fn integral(&self) -> f32 {
        self.integral
    }

    /// The last output `u_{n−1}`.
    pub const fn output(&self) -> f32 {
        self.output
    }

    /// The active gains.
    pub const fn gains(&self) -> Gains {
        self.config.gains()
    }

    /// The configuration.
    pub const fn config(&self) -> &PidConfig {
        &self.config
    }

    /// Automatic or manual.
    pub const fn mode(&self) -> Mode {
        self.mode
    }
}
