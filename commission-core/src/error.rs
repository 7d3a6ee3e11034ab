//! Why an experiment's configuration is refused.

use core::fmt;

/// An experiment configuration that cannot run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExperimentError {
    /// A value is NaN or infinite.
    NonFinite,
    /// The relay's amplitude is negative.
    Amplitude,
    /// An output the experiment would give (bias ± amplitude, rest +
    /// size, or the rest value) lies outside the output limits.
    OutsideLimits,
    /// The hysteresis is negative.
    Hysteresis,
    /// The safety band is empty.
    Band,
    /// The lead lies beyond [`crate::MAX_LEAD`] samples either way.
    Lead,
    /// The relay runs 0 samples or more than [`crate::MAX_BUDGET`], or
    /// records none.
    Samples,
}

/// `[low, high]` as a safety band: `low < high` (NaN fails the test too:
/// written as `<` and `else`, not `!(<)`).
pub(crate) const fn band(low: f32, high: f32) -> Result<[f32; 2], ExperimentError> {
    if low < high {
        Ok([low, high])
    } else {
        Err(ExperimentError::Band)
    }
}

impl fmt::Display for ExperimentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "a value is not finite",
            Self::Amplitude => "the relay amplitude must be ≥ 0",
            Self::OutsideLimits => "an output of the experiment lies outside the output limits",
            Self::Hysteresis => "the hysteresis must be ≥ 0",
            Self::Band => "the safety band must be [low, high] with low < high",
            Self::Lead => "the relay's lead must lie within ±2 samples",
            Self::Samples => {
                "the relay must run 1 to 2^22 samples and record from a sample it runs"
            }
        })
    }
}

impl core::error::Error for ExperimentError {}
