//! Many PIDs in lockstep, one per SIMD lane.

use crate::error::ConfigError;
use crate::law::{self, Coefficients, State};
use crate::{Gains, Lane, PidConfig};

/// The result of one [`PidLanes::update`].
#[derive(Clone, Copy, Debug)]
pub struct LaneUpdate<L: Lane> {
    /// `u_n` of every lane, finite and within the limits.
    pub output: L,
    /// Lanes whose setpoint or measurement was not finite (or whose law
    /// overflowed): their state is left as it was and their output is the
    /// held or configured safe output, as [`crate::MeasurementFault`] says
    /// for one [`crate::Pid`].
    pub faulted: L::Mask,
}

/// `L::LANES` PIDs sharing one [`PidConfig`], each with its own gains,
/// stepped together: the host's way of running many loops at once (a
/// stability map puts one grid point in each lane). It runs the law of
/// [`crate::Pid`] — the same code, [`law::step`] — so each lane gives the
/// bits that a `Pid` with that lane's gains gives for the same inputs.
/// Automatic mode only, and gains fixed for the episode (no manual mode, no
/// gain change): what a batch of step tests needs.
///
/// ```
/// use pid_core::{Gains, Lane, OutputLimits, Pid, PidConfig, PidLanes};
/// let config = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?;
/// let gains = Gains::new(2.0, 4.0, 1.0)?;
/// // `f32` is the one-lane case; a SIMD type gives many lanes.
/// let mut lanes = PidLanes::<f32>::new(&config, |_| gains)?;
/// let mut pid = Pid::new(&config, gains)?;
/// for y in [0.0, 1.0, 2.5] {
///     assert_eq!(lanes.update(7.5, y).output, pid.update(7.5, y)?);
/// }
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct PidLanes<'a, L: Lane> {
    config: &'a PidConfig,
    coefficients: Coefficients<L>,
    state: State<L>,
    fresh: L::Mask,
    rebase: L::Mask,
}

impl<'a, L: Lane> PidLanes<'a, L> {
    /// Lanes at rest, lane `i` with `gains(i)`.
    ///
    /// # Errors
    /// The first lane whose gains overflow the discrete coefficients.
    pub fn new(config: &'a PidConfig, gains: impl Fn(usize) -> Gains) -> Result<Self, ConfigError> {
        for i in 0..L::LANES {
            Coefficients::new(gains(i), config)?;
        }
        // Every lane checked above, so the fallback 0 is never taken.
        let lane = |i: usize, pick: fn(Coefficients<f32>) -> f32| {
            Coefficients::new(gains(i), config).map_or(0.0, pick)
        };
        let coefficients = Coefficients {
            kp: L::from_fn(|i| lane(i, |c| c.kp)),
            ki: L::from_fn(|i| lane(i, |c| c.ki)),
            kd: L::from_fn(|i| lane(i, |c| c.kd)),
        };
        Ok(Self {
            config,
            coefficients,
            state: State::rest(config),
            fresh: L::splat_mask(true),
            rebase: L::splat_mask(false),
        })
    }

    /// One sample of every lane.
    #[inline]
    pub fn update(&mut self, setpoint: L, measurement: L) -> LaneUpdate<L> {
        let conditions = law::SampleConditions {
            fresh: self.fresh,
            rebase: self.rebase,
            manual: false,
        };
        let step = law::step(
            &self.coefficients,
            &self.state,
            self.config,
            &conditions,
            setpoint,
            measurement,
        );
        let ok = step.finite;
        let state = &mut self.state;
        state.integral = L::select(ok, step.integral, state.integral);
        state.previous_measurement = L::select(ok, measurement, state.previous_measurement);
        state.previous_derivative = L::select(ok, step.derivative, state.previous_derivative);
        let held = match self.config.fault_output() {
            Some(safe) => L::splat(safe),
            None => state.output,
        };
        state.output = L::select(ok, step.output, held);
        // As `Pid`: a fault restarts the derivative, and with a safe output
        // the lane returns bumplessly from it; a good sample clears both.
        let faulted = !ok;
        self.fresh = faulted;
        self.rebase = faulted & (self.rebase | L::splat_mask(self.config.fault_output().is_some()));
        LaneUpdate {
            output: state.output,
            faulted,
        }
    }

    /// The integral term of every lane, in output units.
    pub const fn integral(&self) -> L {
        self.state.integral
    }
}
