//! `no_std`, allocation-free experiments that a device runs on its own
//! process to commission a loop from nothing, one call per sample like the
//! controller:
//!
//! - [`Relay`]: a relay around an operating point (Åström–Hägglund) that
//!   waits for a settled oscillation and reports the ultimate gain `Ku` and
//!   period `Pu` from its fundamental — the point a classical autotuner
//!   starts from, and what constrains a model fit to the record;
//! - [`Bump`]: an open-loop step of a given size from rest for a given
//!   number of samples, whose record an identification fits.
//!
//! Both end cleanly: at the end, or on a non-finite measurement, a
//! measurement outside the safety band, an oscillation that does not settle
//! within its sample budget, the output goes back to the configured rest
//! value and stays there, with the [`Abort`] reason. Every output lies
//! within the configured limits, whatever the measurements.
//!
//! ```
//! use commission_core::{Progress, Relay, RelayConfig};
//! use pid_core::OutputLimits;
//!
//! // A first-order lag with a 2-sample delay, gain 1.
//! let config = RelayConfig::new(OutputLimits::new(-1.0, 1.0)?, 0.0, 0.5)?.with_budget(2000)?;
//! let (mut ys, mut us) = ([0.0; 512], [0.0; 512]);
//! let mut relay = Relay::new(&config, &mut ys, &mut us);
//! let (mut y, mut line) = (0.0f32, [0.0f32; 2]);
//! let result = loop {
//!     let sample = relay.update(y);
//!     match sample.progress {
//!         Progress::Running => {}
//!         Progress::Done(result) => break result,
//!         Progress::Aborted(why) => panic!("{why:?}"),
//!     }
//!     // y[n+1] = 0.8 y[n] + 0.2 u[n−2]
//!     y = 0.8 * y + 0.2 * line[1];
//!     line = [sample.output, line[0]];
//! };
//! assert!(result.ultimate_gain > 1.0 && result.period_samples > 4.0);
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

mod abort;
mod bump;
mod error;
mod math;
mod progress;
mod relay;
mod relay_config;
mod relay_result;
mod ring;

pub use abort::Abort;
pub use bump::{Bump, BumpConfig};
pub use error::ExperimentError;
pub use progress::{Progress, Sample};
pub use relay::{MAX_TRIALS, Relay};
pub use relay_config::{
    DEFAULT_BUDGET, DEFAULT_LISTEN, HYSTERESIS_SIGMAS, MAX_BUDGET, RelayConfig,
};
pub use relay_result::RelayResult;
pub use ring::Ring;
