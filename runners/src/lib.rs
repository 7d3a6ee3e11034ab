//! Where `pidtune`'s episodes run: the seam between a tuner and the loop
//! it tunes, "run one episode with these gains and report what happened".
//! The simulator is one runner ([`SimulatedRunner`]), a device over a
//! [`link`] another ([`DeviceRunner`]: TCP, serial, QEMU; docs/WIRE.md); the
//! [`Journal`] wraps either and makes a run resumable.

#![deny(missing_docs)]

mod device;
mod error;
mod journal;
pub mod link;
mod simulated;

pub use device::{
    DeviceRunner, ExperimentRecord, HelloJson, LinkStats, LinkTiming, Reopen, refuse_simulator_only,
};
pub use journal::{Journal, Journaled};
pub use simulated::SimulatedRunner;

pub use error::{Error, Result};
use pid_core::Gains;
use sim::Episode;

/// Runs closed-loop step tests under the loop's supervisor.
pub trait EpisodeRunner {
    /// One episode from rest with `gains`: the trajectories, the
    /// supervisor's record, the explored and implemented gains, the metrics.
    ///
    /// # Errors
    /// The episode could not be run (a lost link, a refused table).
    fn run_episode(&mut self, gains: Gains) -> Result<Episode>;
}
