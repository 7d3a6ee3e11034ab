//! The controller's form beyond its gains, as a version 3 table carries it.

#[cfg(feature = "controller-form")]
use crate::{ConfigError, OutputLimits, PidConfig};

/// How the law turns the gains into an output, beyond the gains themselves:
/// the proportional setpoint weight `b` and the derivative filter's time
/// constant `τf` (SEMANTICS §3). [`ControllerSettings::PLAIN`] — `b = 1`, no
/// filter — is the paper's law; a table of any other form is written as
/// version 3, which older readers refuse rather than run without it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ControllerSettings {
    /// `b` of `P = Kp·(b·r − y)`, in `[0, 1]`.
    pub setpoint_weight: f32,
    /// `τf` in seconds of the first-order filter on the derivative term
    /// (`0` = none).
    pub derivative_filter: f32,
}

impl ControllerSettings {
    /// The plain law: `b = 1`, no derivative filter.
    pub const PLAIN: Self = Self {
        setpoint_weight: 1.0,
        derivative_filter: 0.0,
    };

    /// Whether this is [`ControllerSettings::PLAIN`].
    pub fn is_plain(&self) -> bool {
        *self == Self::PLAIN
    }

    /// The controller configuration of this form at `limits` and
    /// `sample_time` (feature `controller-form`): the one place a table's
    /// form becomes a [`PidConfig`], and so the one check of it — the
    /// builders' own (`0 ≤ b ≤ 1`, `τf ≥ 0`, both finite, a finite pole).
    ///
    /// ```
    /// # use pid_core::{ControllerSettings, OutputLimits};
    /// let form = ControllerSettings { setpoint_weight: 0.5, derivative_filter: 2.0 };
    /// let config = form.pid_config(OutputLimits::new(0.0, 1.0)?, 1.0)?;
    /// assert_eq!((config.setpoint_weight(), config.derivative_filter()), (0.5, 2.0));
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    ///
    /// # Errors
    /// The builders' [`ConfigError`].
    #[cfg(feature = "controller-form")]
    pub const fn pid_config(
        &self,
        limits: OutputLimits,
        sample_time: f32,
    ) -> Result<PidConfig, ConfigError> {
        match PidConfig::new(limits, sample_time) {
            Ok(config) => match config.with_derivative_filter(self.derivative_filter) {
                Ok(config) => config.with_setpoint_weight(self.setpoint_weight),
                Err(e) => Err(e),
            },
            Err(e) => Err(e),
        }
    }

    /// Whether [`ControllerSettings::pid_config`] accepts this form at
    /// `sample_time`, as the table reader checks it in place. Hand-written,
    /// not `pid_config(..).is_ok()`: that costs the `controller-form` image
    /// 176 B more flash (3220 B against 3044 B, `scripts/firmware-footprint`).
    /// The test below holds the two to the same verdict.
    #[cfg(feature = "controller-form")]
    pub(crate) fn is_valid(&self, sample_time: f32) -> bool {
        let b = self.setpoint_weight;
        let tf = self.derivative_filter;
        (0.0..=1.0).contains(&b)
            && tf >= 0.0
            && tf.is_finite()
            && (tf / (tf + sample_time)).is_finite()
    }
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self::PLAIN
    }
}

#[cfg(all(test, feature = "controller-form"))]
mod tests {
    use super::ControllerSettings;
    use crate::OutputLimits;

    #[test]
    fn the_readers_check_is_the_builders_verdict() {
        let limits = OutputLimits::new(-1.0, 1.0).unwrap();
        let weights = [
            -1.0,
            -0.0,
            0.0,
            0.5,
            1.0,
            1.000_000_1,
            2.0,
            f32::NAN,
            f32::INFINITY,
        ];
        let filters = [
            -1.0,
            -0.0,
            0.0,
            1e-30,
            0.5,
            1e30,
            f32::MAX,
            f32::NAN,
            f32::INFINITY,
        ];
        for sample_time in [1e-30, 0.5, 1.0, f32::MAX] {
            for setpoint_weight in weights {
                for derivative_filter in filters {
                    let form = ControllerSettings {
                        setpoint_weight,
                        derivative_filter,
                    };
                    assert_eq!(
                        form.is_valid(sample_time),
                        form.pid_config(limits, sample_time).is_ok(),
                        "{form:?} at Δt = {sample_time}"
                    );
                }
            }
        }
    }
}
