//! Why an experiment's configuration is refused.

use core::fmt;

/// An experiment configuration that cannot run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExperimentError {
    /// A value is NaN or infinite.
    NonFinite,
    /// The relay's amplitude is not positive, or the bump's size is 0.
    Amplitude,
    /// An output the experiment would give (bias ± amplitude, rest +
    /// size, or the rest value) lies outside the output limits.
    OutsideLimits,
    /// The hysteresis is negative.
    Hysteresis,
    /// The safety band is empty.
    Band,
    /// A sample count is 0, too small to settle, larger than the record
    /// holds, or a relay's budget beyond [`crate::MAX_BUDGET`].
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
            Self::Amplitude => "the relay amplitude must be > 0 and the bump size not 0",
            Self::OutsideLimits => "an output of the experiment lies outside the output limits",
            Self::Hysteresis => "the hysteresis must be ≥ 0",
            Self::Band => "the safety band must be [low, high] with low < high",
            Self::Samples => "a sample count is 0, too small, or more than the record or the relay's budget (2^22) holds",
        })
    }
}

impl core::error::Error for ExperimentError {}
