//! `no_std`, allocation-free experiments to commission a loop from
//! nothing, split where the footprint wants it:
//!
//! - on the device, [`Relay`]: one call per sample like the controller,
//!   the output `bias ± amplitude` switched as the measurement (judged a
//!   few tenths of a sample ahead) leaves a band around a centre, its
//!   record kept in buffers the caller lends. Of amplitude 0 it is a hold:
//!   the **bump** test from rest, or a record of the operating point. It
//!   ends cleanly: after its samples, or on a non-finite measurement or
//!   one outside the safety band, the output goes back to the rest value
//!   and stays there, with the [`Abort`] reason; every output lies within
//!   the limits whatever the measurements, and a configuration whose
//!   outputs would leave them is refused ([`RelayConfig::check`]);
//! - on the host, reading the records: [`Listened`] (the operating point
//!   and noise band, hence the hysteresis), [`Oscillation`] (whether the
//!   oscillation has settled, [`Abort::NotSettled`] if not, and `G(jω)`
//!   from its fundamental), [`PhaseLock`] (the lead of the next run, and
//!   the ultimate gain `Ku` and period `Pu` once the oscillations straddle
//!   −180°) — the point a classical autotuner starts from, and what
//!   constrains a model fit to the record.
//!
//! The device's part is what an image pays for: docs/BENCHMARKS.md, "The
//! episode server".
//!
//! ```
//! use commission_core::{Listened, Oscillation, PhaseLock, Progress, Relay, RelayConfig};
//! use pid_core::OutputLimits;
//!
//! // A first-order lag with a 2-sample delay, gain 1, from rest.
//! fn run(config: &RelayConfig, y: &mut [f32], u: &mut [f32]) -> usize {
//!     let limits = OutputLimits::new(-1.0, 1.0).unwrap();
//!     let mut relay = Relay::new(config, limits, y, u).unwrap();
//!     let (mut out, mut line) = (0.0f32, [0.0f32; 2]);
//!     loop {
//!         let sample = relay.update(out);
//!         match sample.progress {
//!             Progress::Running => {}
//!             Progress::Done(recorded) => return recorded as usize,
//!             Progress::Aborted(why) => panic!("{why:?}"),
//!         }
//!         // y[n+1] = 0.8 y[n] + 0.2 u[n−2]
//!         out = 0.8 * out + 0.2 * line[1];
//!         line = [sample.output, line[0]];
//!     }
//! }
//! let (mut y, mut u) = ([0.0; 512], [0.0; 512]);
//! // At rest the output is 0 and so is y: no noise, no hysteresis.
//! let rest = Listened::of(&[0.0; 32]).unwrap();
//! let mut lock = PhaseLock::new(rest.centre, rest.hysteresis());
//! let result = loop {
//!     let config = RelayConfig::new(0.0, 0.5, 512).around(rest.centre, rest.hysteresis()).with_lead(lock.lead());
//!     let n = run(&config, &mut y, &mut u);
//!     let seen = Oscillation::measure(&y[..n], &u[..n], lock.lead(), false).unwrap();
//!     if let Some(result) = lock.add(seen) {
//!         break result;
//!     }
//! };
//! assert!(result.ultimate_gain > 1.0 && result.period_samples > 4.0);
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
mod error;
mod listen;
mod oscillation;
mod phase_lock;
mod progress;
mod relay;
mod relay_config;
mod relay_result;

pub use abort::Abort;
pub use error::ExperimentError;
pub use listen::{DEFAULT_LISTEN, HYSTERESIS_SIGMAS, Listened};
pub use oscillation::{MEASURED_PERIODS, Oscillation};
pub use phase_lock::{MAX_TRIALS, PhaseLock};
pub use progress::{Progress, Sample};
pub use relay::Relay;
pub use relay_config::{MAX_BUDGET, MAX_LEAD, RELAY_CONFIG_LEN, RelayConfig};
pub use relay_result::RelayResult;
