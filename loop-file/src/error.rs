//! Why a loop file cannot be resolved: a key that cannot be used as
//! written ([`KeyError`]: the key, the reason, the limit it broke), or a
//! loop whose keys are each fine but which cannot be run.

use core::fmt;

use pid_core::Gains;

use crate::MAX_DELAY_SAMPLES;

/// A loop file that cannot be resolved.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A key that cannot be used as written, or keys that disagree.
    #[error(transparent)]
    Key(#[from] KeyError),
    /// At rest after the step the plant needs an input outside the output
    /// limits ([`crate::check_holds_setpoint`]).
    #[error(
        "the actuator cannot hold the setpoint: at rest after the step it needs {need}, outside \
         loop.u_limits [{lo}, {hi}]; widen the limits or change loop.setpoint"
    )]
    CannotHoldSetpoint {
        /// The input needed, and why (`u = r/G(0) = …`).
        need: String,
        /// The lower output limit.
        lo: f64,
        /// The upper output limit.
        hi: f64,
    },
    /// Valid gains whose discrete coefficients overflow at the loop's `Δt`
    /// ([`crate::check_gains_fit`]).
    #[error(
        "the controller cannot run Kp {} τI {} τD {} at Δt = {sample_time} s: {why}",
        shown(gains.kp()),
        shown(gains.ti()),
        shown(gains.td())
    )]
    GainsDoNotFit {
        /// The gains.
        gains: Gains,
        /// The loop's sample time, s.
        sample_time: f64,
        /// Which coefficient overflows.
        why: &'static str,
    },
    /// `[ranges]` reach gains that do not fit the controller.
    #[error("[ranges] reach gains that do not fit: {0}")]
    RangesDoNotFit(Box<Error>),
    /// The baseline lies outside `[ranges]`.
    #[error("the baseline [{}, {}, {}] lies outside [ranges]", .0.kp(), .0.ti(), .0.td())]
    BaselineOutsideRanges(Gains),
    /// The dead time is longer than [`MAX_DELAY_SAMPLES`] samples.
    #[error(
        "the dead time is {0} samples, more than {MAX_DELAY_SAMPLES}: the exact stability test of \
         every gain set grows with the cube of it (a longer sample_time shortens it)"
    )]
    DeadTimeTooLong(f64),
    /// No detuning of the derived baseline is stable on every model of the
    /// set.
    #[error(
        "no detuning of the derived baseline is stable on every model of the set: give [baseline]"
    )]
    NoCertifiedBaseline,
    /// No point of the grid meets `[tuning]`'s robustness constraint.
    #[error("no grid point meets the robustness constraint ([tuning]): widen [ranges] or relax it")]
    NoFeasiblePoint,
    /// The plant model.
    #[error("plant: {0}")]
    Model(#[from] sim::ModelError),
    /// No safe baseline for the plant.
    #[error("baseline: {0}")]
    Design(#[from] sim::DesignError),
    /// The simulated loop cannot be built.
    #[error("{0}")]
    Setup(#[from] sim::SetupError),
    /// Gains that the core refuses.
    #[error("gains: {0}")]
    Gains(#[from] pid_core::ConfigError),
}

/// `v` as a message shows a number (a gain, a flag's value): plain in
/// `1e-4..1e6` and 0, else in `e` notation — never the 300 digits of
/// `1e300` written out. Every refusal of the loop file, the CLI and the
/// link formats its numbers so.
///
/// ```
/// assert_eq!(loop_file::shown(2.5f32), "2.5");
/// assert_eq!(loop_file::shown(1e300), "1e300");
/// assert_eq!(loop_file::shown(-1.0), "-1");
/// ```
pub fn shown<T>(v: T) -> String
where
    T: Copy + Into<f64> + core::fmt::Display + core::fmt::LowerExp,
{
    let magnitude = v.into().abs();
    if magnitude == 0.0 || (1e-4..1e6).contains(&magnitude) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A key of the loop file (or a flag standing for one) that cannot be used
/// as written.
///
/// ```
/// use loop_file::{KeyError, Reason};
///
/// let e = KeyError::limit("supervisor.lambda", "be ≥ 1");
/// assert_eq!(e.key, "supervisor.lambda");
/// assert_eq!(e.to_string(), "key 'supervisor.lambda' must be ≥ 1");
/// assert!(matches!(e.reason, Reason::OutOfRange { .. }));
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeyError {
    /// The key, dotted (`loop.setpoint`; `supervisor.divergence_*` for a
    /// group), or the flag (`--plant-gain`).
    pub key: String,
    /// What is wrong with it.
    pub reason: Reason,
}

/// What is wrong with a key.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Reason {
    /// The key is missing where `with` needs it.
    Required {
        /// What needs it (`[plant]`).
        with: &'static str,
    },
    /// The value lies outside what the key takes.
    OutOfRange {
        /// What the value must do (`be > 0`, `lie in [0, 1)`).
        limit: String,
        /// Why the limit is there, if a reader needs to know.
        why: Option<&'static str>,
    },
    /// A word the key does not know.
    Unknown {
        /// The word given.
        value: String,
        /// The words it takes.
        accepted: &'static str,
    },
    /// The key does not apply to the plant's kind.
    NotApplicable {
        /// The plant's kind.
        kind: &'static str,
    },
    /// The key may not be given with `other`.
    Excludes {
        /// The other key.
        other: &'static str,
    },
    /// The key is at odds with the rest of the file (or needs what it
    /// does not give).
    AtOdds {
        /// How, as it follows the key's name (`needs a [plant]`).
        why: String,
    },
    /// The value cannot be used as given: the message says why (often the
    /// error of the type it builds).
    Malformed(String),
}

impl KeyError {
    /// `key` must meet `limit`.
    pub fn limit(key: impl Into<String>, limit: impl Into<String>) -> Self {
        Self::new(
            key,
            Reason::OutOfRange {
                limit: limit.into(),
                why: None,
            },
        )
    }

    /// `key` must meet `limit`, for the reason `why`.
    pub fn limit_because(
        key: impl Into<String>,
        limit: impl Into<String>,
        why: &'static str,
    ) -> Self {
        Self::new(
            key,
            Reason::OutOfRange {
                limit: limit.into(),
                why: Some(why),
            },
        )
    }

    /// `key` with `reason`.
    pub fn new(key: impl Into<String>, reason: Reason) -> Self {
        Self {
            key: key.into(),
            reason,
        }
    }

    /// `key`'s value cannot be used as given, for the reason `error`.
    pub fn malformed(key: impl Into<String>, error: impl fmt::Display) -> Self {
        Self::new(key, Reason::Malformed(error.to_string()))
    }

    /// `key` is at odds with the rest of the file: `why` follows its name.
    pub fn at_odds(key: impl Into<String>, why: impl Into<String>) -> Self {
        Self::new(key, Reason::AtOdds { why: why.into() })
    }
}

impl fmt::Display for KeyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let key = &self.key;
        // A flag is named as it is typed; a group of keys (`…_*`) is plural.
        let named = if key.starts_with("--") {
            key.clone()
        } else if key.ends_with('*') {
            format!("keys '{key}'")
        } else {
            format!("key '{key}'")
        };
        match &self.reason {
            Reason::Required { with } => write!(f, "{named} is required with {with}"),
            Reason::OutOfRange { limit, why: None } => write!(f, "{named} must {limit}"),
            Reason::OutOfRange {
                limit,
                why: Some(why),
            } => write!(f, "{named} must {limit}: {why}"),
            Reason::Unknown { value, accepted } => {
                write!(f, "{named} is '{value}': use {accepted}")
            }
            Reason::NotApplicable { kind } => {
                write!(f, "{named} does not apply to this [plant] ({kind})")
            }
            Reason::Excludes { other } => {
                write!(f, "keys '{key}' and '{other}' exclude each other")
            }
            Reason::AtOdds { why } => write!(f, "{named} {why}"),
            Reason::Malformed(why) => write!(f, "{named}: {why}"),
        }
    }
}

impl std::error::Error for KeyError {}

/// The crate's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
