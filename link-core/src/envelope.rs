//! The loops a device runs besides its own: what it checks a host's loop
//! against before it adopts it (protocol 3).

use crate::OperatingPoint;
use crate::message::LoopSettings;
use serde::{Deserialize, Serialize};

/// A device's compile-time bounds on the loops it adopts from a host
/// ([`crate::Request::Adopt`]). A device without one runs only the loop it
/// was built with.
///
/// ```
/// use link_core::{Envelope, LoopSettings, OperatingPoint, Unadmitted};
/// let envelope = Envelope { sample_time: 1.0, limits: [0.0, 100.0], setpoints: [0.0, 60.0] };
/// let settings = LoopSettings {
///     sample_time: 1.0,
///     limits: [0.0, 60.0],
///     ranges: [0.1, 10.0, 1.0, 100.0, 0.0, 10.0],
///     baseline: [2.0, 50.0, 0.0],
///     benchmark_mse: 30.0,
///     lambda: 1.0,
///     episode_len: 200,
/// };
/// let zero = OperatingPoint::ZERO;
/// assert_eq!(envelope.admits(&settings, zero, 256), Ok(()));
/// assert_eq!(envelope.admits(&settings, zero, 100), Err(Unadmitted::EpisodeTooLong));
/// let wide = LoopSettings { limits: [-20.0, 100.0], ..settings };
/// assert_eq!(envelope.admits(&wide, zero, 256), Err(Unadmitted::Limits));
/// // In deviations from an output of 20 at rest: −20 … 80 of the actuator's 0 … 100.
/// let rest = OperatingPoint { u: 20.0, y: 0.0 };
/// let around = LoopSettings { limits: [-20.0, 80.0], ..settings };
/// assert_eq!(envelope.admits(&around, rest, 256), Ok(()));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// The process's own sample time (s): an adopted loop states exactly
    /// this `Δt` (the device samples at one rate).
    pub sample_time: f32,
    /// The range the actuator takes, `[min, max]`: an adopted loop's output
    /// limits, moved to the actuator's units by its operating point, lie
    /// inside it.
    pub limits: [f32; 2],
    /// The setpoints an episode may ask for, `[min, max]`, in the units the
    /// device reports `y` in.
    pub setpoints: [f32; 2],
}

/// Why a loop lies outside a device's [`Envelope`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Unadmitted {
    /// Another sample time than the device's.
    SampleTime,
    /// Output limits outside the device's range.
    Limits,
    /// Episodes longer than the device's buffer.
    EpisodeTooLong,
    /// The device's own fault output lies outside the loop's limits.
    FaultOutput,
}

impl Envelope {
    /// Whether `settings` at the operating point `at`, with episodes of up
    /// to `max_samples`, lie inside.
    ///
    /// # Errors
    /// The first bound `settings` break.
    pub fn admits(
        &self,
        settings: &LoopSettings,
        at: OperatingPoint,
        max_samples: usize,
    ) -> Result<(), Unadmitted> {
        if settings.sample_time.to_bits() != self.sample_time.to_bits() {
            return Err(Unadmitted::SampleTime);
        }
        let [min, max] = at.output_limits(settings.limits);
        if !(min >= self.limits[0] && max <= self.limits[1]) {
            return Err(Unadmitted::Limits);
        }
        if usize::try_from(settings.episode_len).map_or(true, |len| len > max_samples) {
            return Err(Unadmitted::EpisodeTooLong);
        }
        Ok(())
    }

    /// Whether an episode may step to `setpoint`, in the units the device
    /// reports (an adopted loop's setpoint plus its `y_rest`).
    pub fn holds_setpoint(&self, setpoint: f32) -> bool {
        setpoint >= self.setpoints[0] && setpoint <= self.setpoints[1]
    }
}
