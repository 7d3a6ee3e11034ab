//! The relay a host asks a device to run on its process to commission a
//! loop (protocol version 6; `commission-core` runs it), and its end.

use serde::{Deserialize, Serialize};

/// Run the relay on the process: a relay test, or of amplitude 0 a bump
/// test or a record at the operating point
/// ([`commission_core::RelayConfig`]). The record comes back in sample
/// chunks, then [`ExperimentDone`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRelay<'a> {
    /// The host's number for it; a repeat is answered from the cache.
    pub id: u32,
    /// What to run, in the device's own units (its output limits):
    /// [`commission_core::RelayConfig::to_bytes`].
    pub relay: &'a [u8],
}

/// How an experiment ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ExperimentOutcome {
    /// It ran all its samples.
    Ran,
    /// It stopped early ([`commission_core::Abort::code`]).
    Aborted(u8),
}

/// The end of experiment `id`: its outcome, after `samples` recorded
/// samples in chunks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ExperimentDone {
    /// The experiment.
    pub id: u32,
    /// Answered from the cache.
    pub cached: bool,
    /// Samples the experiment ran.
    pub ran: u32,
    /// Samples recorded and sent (from the configured first on, as many as
    /// the device holds).
    pub samples: u32,
    /// How it ended.
    pub outcome: ExperimentOutcome,
}
