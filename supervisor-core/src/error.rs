//! Errors of the supervisor and of table loading.

use core::fmt;
use pid_core::{ConfigError, TableError};

/// Invalid supervisor settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SupervisorError {
    /// The benchmark `R_bmk` is not a finite number above zero.
    InvalidBenchmark,
    /// `λ` is not a finite number `≥ 1`.
    InvalidLambda,
    /// The episode length `T` is zero or above [`pid_core::MAX_EPISODE_LEN`].
    InvalidEpisodeLength,
    /// The baseline gains do not fit the PID configuration.
    Baseline(ConfigError),
    /// A trajectory's costs are not finite, non-negative and
    /// non-decreasing with a last value above zero.
    InvalidTrajectory,
    /// A divergence rule's rises or floor are out of range.
    InvalidDivergence,
    /// A rule other than the paper's needs `T ≥ 32`.
    EpisodeTooShortForRule,
    /// The controller's rule state cannot run the configuration's rule
    /// (a [`crate::PaperOnly`] controller given another rule, or a
    /// forgetting cost).
    UnsupportedRule,
    /// A forgetting cost's time constant is 0 or above 2^24 samples, or
    /// the rule follows a trajectory (which needs episodes).
    InvalidForgetting,
    /// A cost weight is not finite and above zero (feature
    /// `weighted-cost`).
    #[cfg(feature = "weighted-cost")]
    InvalidCostWeight,
}

impl fmt::Display for SupervisorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidBenchmark => f.write_str("benchmark R_bmk must be finite and > 0"),
            Self::InvalidLambda => f.write_str("lambda must be finite and >= 1"),
            Self::InvalidEpisodeLength => {
                f.write_str("episode length must lie in 1..=2^24 samples")
            }
            Self::Baseline(e) => write!(f, "baseline gains: {e}"),
            Self::InvalidTrajectory => f.write_str(
                "trajectory: running costs must be finite, >= 0, non-decreasing, the last > 0",
            ),
            Self::InvalidDivergence => {
                f.write_str("divergence rule: rises must be >= 1, decay in (0, 1], floor in [0, 1]")
            }
            Self::EpisodeTooShortForRule => {
                f.write_str("a rule other than the paper's needs episodes of 32 samples or more")
            }
            Self::UnsupportedRule => {
                f.write_str("this controller runs the paper's rule only (use AnyRule)")
            }
            Self::InvalidForgetting => f.write_str(
                "forgetting: time constant must lie in 1..=2^24 samples, with no trajectory rule",
            ),
            #[cfg(feature = "weighted-cost")]
            Self::InvalidCostWeight => f.write_str("a cost weight must be finite and > 0"),
        }
    }
}

impl core::error::Error for SupervisorError {}

impl From<ConfigError> for SupervisorError {
    fn from(e: ConfigError) -> Self {
        Self::Baseline(e)
    }
}

/// A gain table that could not be put into service; the controller runs on
/// its baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoadError {
    /// The table failed a check.
    Table(TableError),
    /// The table was trained at another sample time than the controller's.
    SampleTimeMismatch,
    /// The table was trained for another form of the law (setpoint weight,
    /// derivative filter: [`pid_core::ControllerSettings`]) than the
    /// controller's configuration runs (feature `controller-form`).
    #[cfg(feature = "controller-form")]
    ControllerMismatch,
    /// The table's gains do not fit this controller's configuration.
    Gains(ConfigError),
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Table(e) => write!(f, "gain table refused: {e}"),
            Self::SampleTimeMismatch => {
                f.write_str("gain table refused: trained at another sample time")
            }
            #[cfg(feature = "controller-form")]
            Self::ControllerMismatch => f.write_str(
                "gain table refused: trained with another setpoint weight or derivative filter",
            ),
            Self::Gains(e) => write!(f, "gain table refused: {e}"),
        }
    }
}

impl core::error::Error for LoadError {}

impl From<TableError> for LoadError {
    fn from(e: TableError) -> Self {
        Self::Table(e)
    }
}
