//! Where an adopted loop's deviations are measured from, in the device's
//! own units (protocol 4).

use serde::{Deserialize, Serialize};

/// The output and the measurement at rest, in the units the device
/// actuates and reports: a loop's signals are deviations from them
/// (`[loop] rest` of the loop file). A device that reports absolute
/// measurements runs an adopted loop on `y − y_rest` and applies
/// `u_rest + u`; the controller, its limits and its supervisor stay in
/// deviations, so an episode that starts at rest starts at `u = 0` without
/// a bump and the law is the host's bit for bit. Zero for a device that
/// reports deviations.
///
/// ```
/// use link_core::OperatingPoint;
/// let rest = OperatingPoint { u: 12.5, y: 21.0 };
/// assert_eq!(rest.deviation(23.5), 2.5);
/// assert_eq!(rest.applied(-2.5), 10.0);
/// assert_eq!(rest.output_limits([-12.5, 87.5]), [0.0, 100.0]);
/// assert!(OperatingPoint::ZERO.is_zero() && !rest.is_zero());
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OperatingPoint {
    /// `u_rest`: the actuator's output at rest.
    pub u: f32,
    /// `y_rest`: the measurement at rest.
    pub y: f32,
}

impl OperatingPoint {
    /// No offset: a device that reports deviations from rest.
    pub const ZERO: Self = Self { u: 0.0, y: 0.0 };

    /// Whether both are zero (`-0.0` counts as zero).
    pub fn is_zero(&self) -> bool {
        self.u == 0.0 && self.y == 0.0
    }

    /// The loop's measurement of a reported `y`: its deviation from rest.
    /// (`y − 0.0` is `y` bit for bit, so a zero point changes nothing.)
    pub fn deviation(&self, reported: f32) -> f32 {
        reported - self.y
    }

    /// The actuator's output of a controller output `u` in deviation.
    pub fn applied(&self, output: f32) -> f32 {
        output + self.u
    }

    /// The controller output (in deviation) of an actuator output.
    pub fn deviation_of_output(&self, applied: f32) -> f32 {
        applied - self.u
    }

    /// A loop's output limits in the actuator's units.
    pub fn output_limits(&self, limits: [f32; 2]) -> [f32; 2] {
        [self.applied(limits[0]), self.applied(limits[1])]
    }
}
