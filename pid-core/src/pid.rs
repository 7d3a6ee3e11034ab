//! The PID state machine: one call per sample.

use crate::error::{ConfigError, Param};
use crate::law::{self, Coefficients, State};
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

/// The conditions that take an update off its common path, one bit each,
/// so that the common path tests them all with one load and one branch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Conditions(u8);

impl Conditions {
    /// [`Mode::Manual`].
    const MANUAL: u8 = 1;
    /// No previous measurement to differentiate against (start, reset, fault).
    const FRESH_DERIVATIVE: u8 = 2;
    /// The next automatic sample sets `I` so that the output is unchanged.
    const REBASE_INTEGRAL: u8 = 4;

    const fn has(self, bit: u8) -> bool {
        self.0 & bit != 0
    }

    const fn set(&mut self, bit: u8) {
        self.0 |= bit;
    }

    const fn clear(&mut self, bit: u8) {
        self.0 &= !bit;
    }
}

/// Discrete position-form PID of SEMANTICS §3 (paper eq. 1–3).
///
/// - derivative on measurement, `y_{−1} = y_0` (no kick, first `D = 0`);
/// - the integral `I` kept in output units, so a gain change leaves the
///   integral contribution continuous;
/// - sign-aware conditional integration: while the output would saturate,
///   the integral does not move further into saturation but may move out;
/// - NaN / ±∞ never enter the state ([`MeasurementFault`]).
///
/// The controller borrows its [`PidConfig`] and keeps only what changes:
/// the gains' discrete coefficients and four state variables (36 bytes on a
/// 32-bit target).
///
/// ```
/// use pid_core::{Gains, OutputLimits, Pid, PidConfig};
/// let config = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?;
/// let mut pid = Pid::new(&config, Gains::new(2.0, 4.0, 0.0)?)?;
/// // e = 1: P = 2, I = Kp·Δt/τI·e = 0.5
/// assert_eq!(pid.update(1.0, 0.0), Ok(2.5));
/// assert_eq!(pid.integral(), 0.5);
/// # Ok::<(), pid_core::ConfigError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Pid<'a> {
    config: &'a PidConfig,
    coefficients: Coefficients<f32>,
    state: State<f32>,
    conditions: Conditions,
}

impl<'a> Pid<'a> {
    /// A controller at rest with `gains`: zero integral, output `0`
    /// saturated into the limits, automatic mode.
    ///
    /// # Errors
    /// The gains overflow the discrete coefficients at this sample time.
    pub fn new(config: &'a PidConfig, gains: Gains) -> Result<Self, ConfigError> {
        Ok(Self {
            config,
            coefficients: Coefficients::new(gains, config)?,
            state: State::rest(config),
            conditions: Conditions(Conditions::FRESH_DERIVATIVE),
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
    /// # let config = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let mut pid = Pid::new(&config, Gains::new(2.0, 4.0, 0.0)?)?;
    /// let u = pid.update(1.0, 0.0).unwrap_or_else(|fault| fault.output);
    /// let held = pid.update(1.0, f32::NAN).unwrap_err().output;
    /// assert_eq!(held, u);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    // Always inlined: the common path is a dozen operations, and a call
    // would cost as much again.
    #[inline(always)]
    pub fn update(&mut self, setpoint: f32, measurement: f32) -> Result<f32, MeasurementFault> {
        // The common sample — automatic, a previous measurement, no rebase,
        // output inside the limits — in straight-line code; everything else
        // in `update_general`. Same law, same order of operations, so both
        // give the same bits.
        if self.conditions.0 == 0 {
            let Coefficients { kp, ki, kd } = self.coefficients;
            let state = &mut self.state;
            let error = setpoint - measurement;
            let derivative = self.config.filter_pole() * state.previous_derivative
                + kd * (state.previous_measurement - measurement);
            let integrated = state.integral + ki * error;
            let proportional =
                kp * law::proportional_input(self.config, setpoint, measurement, error);
            let output = proportional + integrated + derivative;
            let limits = self.config.limits();
            // Inside the limits means unsaturated, so SEMANTICS §3 integrates and
            // nothing is clamped. It also means finite: NaN or ±∞ in any
            // input or term makes the sum NaN or ±∞, which fails both tests.
            if output >= limits.min() && output <= limits.max() {
                state.integral = integrated;
                state.previous_measurement = measurement;
                state.previous_derivative = derivative;
                state.output = output;
                return Ok(output);
            }
        }
        self.update_general(setpoint, measurement)
    }

    /// Every case of the law ([`law::step`]): saturation, manual mode, a
    /// rebase of the integral, the first sample, non-finite inputs. Out of
    /// line, so that every caller inlines only the common path (its
    /// instruction count on a Cortex-M4: docs/BENCHMARKS.md).
    #[inline(never)]
    fn update_general(&mut self, setpoint: f32, measurement: f32) -> Result<f32, MeasurementFault> {
        let manual = self.conditions.has(Conditions::MANUAL);
        let conditions = law::SampleConditions {
            fresh: self.conditions.has(Conditions::FRESH_DERIVATIVE),
            rebase: self.conditions.has(Conditions::REBASE_INTEGRAL),
            manual,
        };
        let step = law::step(
            &self.coefficients,
            &self.state,
            self.config,
            &conditions,
            setpoint,
            measurement,
        );
        if !step.finite {
            return Err(self.fault());
        }
        self.state = State {
            integral: step.integral,
            previous_measurement: measurement,
            previous_derivative: step.derivative,
            output: step.output,
        };
        self.conditions.clear(Conditions::FRESH_DERIVATIVE);
        if !manual {
            self.conditions.clear(Conditions::REBASE_INTEGRAL);
        }
        Ok(step.output)
    }

    // Inlined into its one caller, `update_general`, itself out of line:
    // a call of its own costs flash (docs/BENCHMARKS.md).
    #[inline(always)]
    fn fault(&mut self) -> MeasurementFault {
        self.conditions.set(Conditions::FRESH_DERIVATIVE);
        if let Some(safe) = self.config.fault_output() {
            self.state.output = safe;
            self.conditions.set(Conditions::REBASE_INTEGRAL);
        }
        MeasurementFault {
            output: self.state.output,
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
    /// # let config = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let mut pid = Pid::new(&config, Gains::new(2.0, 4.0, 0.0)?)?;
    /// pid.update(1.0, 0.0);
    /// let before = pid.integral();
    /// pid.set_gains(Gains::new(5.0, 0.0, 1.0)?)?;
    /// assert_eq!(pid.integral(), before);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub fn set_gains(&mut self, gains: Gains) -> Result<(), ConfigError> {
        self.coefficients = Coefficients::new(gains, self.config)?;
        if self.config.bumpless_gain_change() {
            self.conditions.set(Conditions::REBASE_INTEGRAL);
        }
        Ok(())
    }

    /// Switches to new gains bumplessly, whatever the configuration: the
    /// next update re-initialises the integral so that the output continues
    /// from the last one (a supervisor's bumpless switch to its baseline).
    ///
    /// # Errors
    /// The gains overflow the discrete coefficients; the old gains stay.
    ///
    /// ```
    /// # use pid_core::{Gains, OutputLimits, Pid, PidConfig};
    /// # let config = PidConfig::new(OutputLimits::new(-100.0, 100.0)?, 1.0)?;
    /// let mut pid = Pid::new(&config, Gains::new(2.0, 4.0, 0.0)?)?;
    /// let u = pid.update(1.0, 0.0).unwrap();
    /// pid.set_gains_bumpless(Gains::new(9.0, 2.0, 0.0)?)?;
    /// assert_eq!(pid.update(1.0, 0.0), Ok(u));
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub fn set_gains_bumpless(&mut self, gains: Gains) -> Result<(), ConfigError> {
        self.set_gains(gains)?;
        self.conditions.set(Conditions::REBASE_INTEGRAL);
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
    /// # let config = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let mut pid = Pid::new(&config, Gains::new(2.0, 4.0, 0.0)?)?;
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
        self.state.output = output;
        self.conditions.set(Conditions::MANUAL);
        Ok(())
    }

    /// Returns control to the law; the first automatic sample re-initialises
    /// the integral so that the output continues from the manual value.
    pub fn set_automatic(&mut self) {
        if self.conditions.has(Conditions::MANUAL) {
            self.conditions.clear(Conditions::MANUAL);
            self.conditions.set(Conditions::REBASE_INTEGRAL);
        }
    }

    /// Back to rest (as [`Pid::new`]), keeping the configuration and gains.
    ///
    /// ```
    /// # use pid_core::{Gains, OutputLimits, Pid, PidConfig};
    /// # let config = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let mut pid = Pid::new(&config, Gains::new(2.0, 4.0, 0.0)?)?;
    /// pid.update(1.0, 0.0);
    /// pid.reset();
    /// assert_eq!(pid.integral(), 0.0);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub fn reset(&mut self) {
        self.state = State::rest(self.config);
        self.conditions = Conditions(Conditions::FRESH_DERIVATIVE);
    }

    /// The integral term `I`, in output units.
    pub const fn integral(&self) -> f32 {
        self.state.integral
    }

    /// The last output `u_{n−1}`.
    pub const fn output(&self) -> f32 {
        self.state.output
    }

    /// Whether `gains` are the ones in force (the same discrete
    /// coefficients). The controller keeps coefficients, not gains: it
    /// answers this question instead of returning them.
    ///
    /// ```
    /// # use pid_core::{Gains, OutputLimits, Pid, PidConfig};
    /// # let config = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let gains = Gains::new(2.0, 4.0, 0.0)?;
    /// let pid = Pid::new(&config, gains)?;
    /// assert!(pid.runs(gains));
    /// assert!(!pid.runs(Gains::new(2.0, 4.0, 1.0)?));
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub fn runs(&self, gains: Gains) -> bool {
        Coefficients::new(gains, self.config) == Ok(self.coefficients)
    }

    /// The configuration.
    pub const fn config(&self) -> &'a PidConfig {
        self.config
    }

    /// Automatic or manual.
    pub const fn mode(&self) -> Mode {
        if self.conditions.has(Conditions::MANUAL) {
            Mode::Manual
        } else {
            Mode::Automatic
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::OutputLimits;
    use std::boxed::Box;

    /// A configuration that outlives the test's controller.
    fn leak(config: PidConfig) -> &'static PidConfig {
        Box::leak(Box::new(config))
    }

    fn config(min: f32, max: f32) -> PidConfig {
        PidConfig::new(OutputLimits::new(min, max).unwrap(), 1.0).unwrap()
    }

    fn pid(kp: f32, ti: f32, td: f32, min: f32, max: f32) -> Pid<'static> {
        Pid::new(leak(config(min, max)), Gains::new(kp, ti, td).unwrap()).unwrap()
    }

    #[test]
    fn hand_computed_sequence() {
        // Kp = 2, τI = 4 → Ki = 0.5; τD = 1 → Kd = 2; u ∈ [0, 10]; r = 5.
        let mut c = pid(2.0, 4.0, 1.0, 0.0, 10.0);
        // n0: e=5, P=10, D=0, inc=2.5, v=12.5 > 10 with inc > 0 → hold I.
        assert_eq!(c.update(5.0, 0.0), Ok(10.0));
        assert_eq!(c.integral(), 0.0);
        // n1: e=4, P=8, D=2·(0−1)=−2, inc=2, v=8 → I=2.
        assert_eq!(c.update(5.0, 1.0), Ok(8.0));
        assert_eq!(c.integral(), 2.0);
        // n2: e=2, P=4, D=2·(1−3)=−4, inc=1, v=3 → I=3.
        assert_eq!(c.update(5.0, 3.0), Ok(3.0));
        assert_eq!(c.integral(), 3.0);
    }

    #[test]
    fn zero_integral_time_means_no_integral() {
        let mut c = pid(2.0, 0.0, 0.0, -100.0, 100.0);
        for _ in 0..10 {
            assert_eq!(c.update(1.0, 0.0), Ok(2.0));
        }
        assert_eq!(c.integral(), 0.0);
    }

    #[test]
    fn saturated_integral_moves_back_out() {
        // A fast rise (large negative D) lets I wind past the upper limit.
        let mut c = pid(1.0, 1.0, 10.0, 0.0, 10.0);
        for y in [0.0, 2.0, 4.0, 6.0, 6.0, 10.5] {
            c.update(10.0, y).unwrap();
        }
        assert_eq!(c.integral(), 18.0);
        // e = −0.5: v = −0.5 + (18 − 0.5) = 17 > u_max, but inc < 0. The
        // plain "never integrate while saturated" rule would freeze I here.
        assert_eq!(c.update(10.0, 10.5), Ok(10.0));
        assert_eq!(c.integral(), 17.5);
    }

    #[test]
    fn integral_frozen_while_pushing_further_into_saturation() {
        let mut c = pid(10.0, 1.0, 0.0, 0.0, 10.0);
        c.update(5.0, 0.0).unwrap();
        let i = c.integral();
        for _ in 0..5 {
            assert_eq!(c.update(5.0, 0.0), Ok(10.0));
            assert_eq!(c.integral(), i);
        }
    }

    #[test]
    fn non_finite_measurement_holds_and_recovers() {
        let mut c = pid(2.0, 4.0, 1.0, 0.0, 10.0);
        let u = c.update(5.0, 1.0).unwrap();
        let integral = c.integral();
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(c.update(5.0, bad), Err(MeasurementFault { output: u }));
            assert_eq!(c.update(bad, 1.0), Err(MeasurementFault { output: u }));
        }
        assert_eq!(c.integral(), integral);
        // Derivative restarts: D = 0 at the first finite sample.
        // e = 3: P = 6, inc = 1.5, I = I + 1.5.
        let expected = 6.0 + (integral + 1.5);
        assert_eq!(c.update(5.0, 2.0), Ok(expected));
    }

    #[test]
    fn overflowing_measurement_is_a_fault() {
        let mut c = pid(10.0, 1.0, 10.0, 0.0, 10.0);
        c.update(0.0, 0.0).unwrap();
        assert!(c.update(f32::MAX, -f32::MAX).is_err());
        assert!(c.integral().is_finite());
    }

    #[test]
    fn safe_output_then_bumpless_recovery() {
        let gains = Gains::new(2.0, 4.0, 0.0).unwrap();
        let config = PidConfig::new(OutputLimits::new(0.0, 10.0).unwrap(), 1.0)
            .unwrap()
            .with_fault_output(Some(1.0))
            .unwrap();
        let mut c = Pid::new(&config, gains).unwrap();
        c.update(5.0, 3.0).unwrap();
        assert_eq!(
            c.update(5.0, f32::NAN),
            Err(MeasurementFault { output: 1.0 })
        );
        assert_eq!(c.update(5.0, 3.0), Ok(1.0));
    }

    #[test]
    fn gain_change_keeps_integral_term() {
        let mut c = pid(2.0, 4.0, 0.0, -100.0, 100.0);
        c.update(5.0, 0.0).unwrap();
        c.update(5.0, 1.0).unwrap();
        let before = c.integral();
        c.set_gains(Gains::new(7.0, 0.0, 3.0).unwrap()).unwrap();
        assert_eq!(c.integral(), before);
        // τI = 0 now: the integral contribution stays, it does not grow.
        c.update(5.0, 1.0).unwrap();
        assert_eq!(c.integral(), before);
    }

    #[test]
    fn bumpless_gain_change_keeps_output() {
        let gains = Gains::new(2.0, 4.0, 1.0).unwrap();
        let config = PidConfig::new(OutputLimits::new(-100.0, 100.0).unwrap(), 1.0)
            .unwrap()
            .with_bumpless_gain_change(true);
        let mut c = Pid::new(&config, gains).unwrap();
        c.update(5.0, 0.0).unwrap();
        let u = c.update(5.0, 1.0).unwrap();
        c.set_gains(Gains::new(9.0, 2.0, 4.0).unwrap()).unwrap();
        assert_eq!(c.update(5.0, 1.0), Ok(u));
        // and the law runs with the new gains afterwards
        assert_ne!(c.update(5.0, 2.0), Ok(u));
    }

    #[test]
    fn derivative_filter_smooths_a_step() {
        let gains = Gains::new(1.0, 0.0, 1.0).unwrap();
        let config = PidConfig::new(OutputLimits::new(-100.0, 100.0).unwrap(), 1.0)
            .unwrap()
            .with_derivative_filter(1.0)
            .unwrap();
        let mut c = Pid::new(&config, gains).unwrap();
        c.update(0.0, 0.0).unwrap();
        // Unfiltered D of the step would be −1; the pole 0.5 halves it.
        // P = −1, D = 0.5·0 + 0.5·(−1) = −0.5.
        assert_eq!(c.update(0.0, 1.0), Ok(-1.5));
        // D decays: 0.5·(−0.5) + 0.5·0 = −0.25.
        assert_eq!(c.update(0.0, 1.0), Ok(-1.25));
    }

    #[test]
    fn manual_mode_is_bumpless_both_ways() {
        let mut c = pid(2.0, 4.0, 1.0, 0.0, 100.0);
        c.update(5.0, 0.0).unwrap();
        assert!(c.set_manual(f32::NAN).is_err());
        assert!(c.set_manual(200.0).is_err());
        assert_eq!(c.mode(), Mode::Automatic);
        c.set_manual(42.0).unwrap();
        assert_eq!(c.update(5.0, 3.0), Ok(42.0));
        c.set_automatic();
        assert_eq!(c.update(5.0, 3.0), Ok(42.0));
    }

    #[test]
    fn overflowing_coefficients_are_refused() {
        let gains = Gains::new(1e30, 1e-30, 0.0).unwrap();
        let config = PidConfig::new(OutputLimits::new(0.0, 1.0).unwrap(), 1.0).unwrap();
        assert_eq!(
            Pid::new(&config, gains).err(),
            Some(ConfigError::NonFinite(Param::Ti))
        );
        let mut c = pid(1.0, 1.0, 1.0, 0.0, 1.0);
        let before = c.coefficients;
        assert!(c.set_gains(Gains::new(1e30, 0.0, 1e30).unwrap()).is_err());
        assert_eq!(c.coefficients, before);
    }

    #[test]
    fn common_path_and_general_law_agree() {
        // The same sample through both paths of `update`: same bits.
        let mut fast = pid(2.0, 4.0, 1.0, -100.0, 100.0);
        fast.update(5.0, 1.0).unwrap();
        let mut general = fast.clone();
        for y in [1.5, 2.25, 3.0, 2.5, 4.75] {
            assert_eq!(fast.conditions.0, 0);
            let u = fast.update(5.0, y).unwrap();
            assert_eq!(general.update_general(5.0, y), Ok(u));
            assert_eq!(fast.integral().to_bits(), general.integral().to_bits());
            assert_eq!(fast.state, general.state);
        }
    }

    #[test]
    fn reset_returns_to_rest() {
        let mut c = pid(2.0, 4.0, 1.0, 1.0, 100.0);
        c.update(5.0, 0.0).unwrap();
        c.reset();
        assert_eq!(c.integral(), 0.0);
        assert_eq!(c.output(), 1.0); // 0 saturated into [1, 100]
    }
}
