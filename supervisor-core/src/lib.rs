//! `no_std`, allocation-free running-reward supervisor of the paper's §3.2
//! (SEMANTICS §5), and [`SupervisedPid`], the one-call-per-sample controller that
//! firmware links.
//!
//! During an episode the supervisor accumulates the running reward
//! `RR_n = RR_{n−1} + e_n²/T`. Before each sample's control, if the loop is
//! not yet switched and `RR_{n−1} > λ·R_bmk`, it switches the PID to the
//! baseline gains for the rest of the episode (latched).
//!
//! ```
//! use pid_core::{Gains, OutputLimits, PidConfig};
//! use supervisor_core::{SupervisedPid, SupervisorConfig};
//! let baseline = Gains::new(4.56, 8.85, 5.90)?;
//! let pid = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?;
//! let supervisor = SupervisorConfig::new(baseline, 15.0, 1.0, 200)?;
//! let mut loop_ = SupervisedPid::new(&pid, &supervisor)?;
//! loop_.start_episode(Gains::new(9.0, 2.0, 0.0)?)?;
//! let u = loop_.update(7.5, 0.0).unwrap_or_else(|fault| fault.output);
//! assert!(u >= 0.0 && u <= 100.0);
//! assert_eq!(loop_.record().switched_at, None);
//! # Ok::<(), Box<dyn core::error::Error>>(())
//! ```
#![no_std]
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented,
        clippy::arithmetic_side_effects
    )
)]

mod error;
mod record;
mod rule;
mod rule_state;
mod supervised_pid;
mod supervisor;

pub use error::{LoadError, SupervisorError};
pub use record::EpisodeRecord;
pub use rule::{Divergence, MIN_RULE_EPISODE_LEN, Rule, SEGMENTS, Trajectory};
pub use rule_state::{AnyRule, Continuous, PaperOnly, RuleState};
pub use supervised_pid::SupervisedPid;
pub use supervisor::{Supervisor, SupervisorConfig};

/// The examples of the repository's README, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
struct ReadmeDoctests;
