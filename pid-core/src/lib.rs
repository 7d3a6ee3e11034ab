//! `no_std`, allocation-free f32 PID core for the stability-preserving
//! RL auto-tuner.
//!
//! - [`Pid`]: the position-form law of SEMANTICS §3 with sign-aware conditional
//!   integration, derivative on measurement, integral in output units.
//! - [`PidConfig`], [`OutputLimits`]: validated configuration, `const`
//!   (a `static` one lives in flash), borrowed by the controllers that use it;
//!   [`Gains`]: the tuning, which the controller turns into coefficients.
//! - [`GainTableView`], [`GainTable`]: the trainer's output, checked in place
//!   or copied without allocation, interpolated on a scheduling variable.
//!
//! ```
//! use pid_core::{Gains, OutputLimits, Pid, PidConfig};
//! let config = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?;
//! let mut pid = Pid::new(&config, Gains::new(4.56, 8.85, 5.90)?)?;
//! let u = pid.update(7.5, 0.0).unwrap_or_else(|fault| fault.output);
//! assert!(u > 0.0 && u <= 100.0);
//! # Ok::<(), pid_core::ConfigError>(())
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

mod config;
mod error;
mod gain_table;
mod gains;
mod lane;
mod law;
mod limits;
mod pid;
mod pid_lanes;

pub use config::PidConfig;
pub use error::{ConfigError, Param};
pub use gain_table::{
    CONTROLLER_BLOCK_LEN, ControllerSettings, FORMAT_VERSION, GainTable, GainTableView, MAGIC,
    MAX_EPISODE_LEN, MIN_RULE_EPISODE_LEN, ParamRange, ParamRanges, RULE_BLOCK_LEN, RULE_SEGMENTS,
    RuleKind, RuleSettings, SupervisorSettings, TableEntry, TableError, encoded_len,
};
pub use gains::Gains;
pub use lane::Lane;
pub use limits::OutputLimits;
pub use pid::{MeasurementFault, Mode, Pid};
pub use pid_lanes::{LaneUpdate, PidLanes};

#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
