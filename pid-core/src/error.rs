//! Why a parameter set was refused.

use core::fmt;

/// A parameter of the controller, named in a [`ConfigError`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Param {
    /// Proportional gain `Kp`.
    Kp,
    /// Integral time `τI` in seconds.
    Ti,
    /// Derivative time `τD` in seconds.
    Td,
    /// Lower output limit.
    OutputMin,
    /// Upper output limit.
    OutputMax,
    /// Sample time `Δt` in seconds.
    SampleTime,
    /// Derivative filter time constant in seconds.
    DerivativeFilter,
    /// An output value handed to the controller (manual output, safe output).
    Output,
    /// Proportional setpoint weight `b` (feature `controller-form`).
    #[cfg(feature = "controller-form")]
    SetpointWeight,
}

/// A parameter set that cannot be used. Construction and every change of
/// parameters return this instead of panicking; the controller keeps the
/// parameters it had.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigError {
    /// The parameter is NaN or infinite.
    NonFinite(Param),
    /// The parameter is below zero.
    Negative(Param),
    /// The sample time is zero.
    ZeroSampleTime,
    /// `u_min ≥ u_max`: the output range is empty.
    EmptyOutputRange,
    /// The value lies outside the output limits.
    OutsideLimits(Param),
    /// The parameter is above 1 (a weight; feature `controller-form`).
    #[cfg(feature = "controller-form")]
    AboveOne(Param),
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite(p) => write!(f, "{p:?} is not a finite number"),
            Self::Negative(p) => write!(f, "{p:?} is negative"),
            Self::ZeroSampleTime => f.write_str("sample time is zero"),
            Self::EmptyOutputRange => f.write_str("output limits are empty (u_min >= u_max)"),
            Self::OutsideLimits(p) => write!(f, "{p:?} lies outside the output limits"),
            #[cfg(feature = "controller-form")]
            Self::AboveOne(p) => write!(f, "{p:?} is above 1"),
        }
    }
}

impl core::error::Error for ConfigError {}

/// Checks that `value` is finite and not negative.
pub(crate) const fn non_negative(value: f32, param: Param) -> Result<f32, ConfigError> {
    if !value.is_finite() {
        Err(ConfigError::NonFinite(param))
    } else if value < 0.0 {
        Err(ConfigError::Negative(param))
    } else {
        Ok(value)
    }
}
