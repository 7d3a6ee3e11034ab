//! An episode that holds a load step beside the setpoint step (protocol
//! version 5): the host's `[objective] load` run on the device as the
//! simulator runs it. The types are always built; a server reads and runs
//! [`crate::Request::RunLoadEpisode`] with the feature `load-step` only.

use crate::message::RunEpisode;
use serde::{Deserialize, Serialize};

/// A step `size` added to the process input from sample `from` on, and the
/// weight of each squared error from then on in the episode's running
/// reward (SEMANTICS §4, the simulator's `sim::LoadDisturbance`).
///
/// On a device the process input is its actuator: from `from` on it
/// applies `u + size` (at an operating point, `u_rest + u + size`), held
/// within the actuator's range (the envelope's output limits, or the
/// device's own loop's without one), while the controller and its limits
/// see `u` alone.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoadStep {
    /// The first sample with the step; inside the episode.
    pub from: u32,
    /// The step, in the units of `u`; finite.
    pub size: f32,
    /// The weight of each squared error from `from` on (`β`, finite and
    /// positive; 1 weighs nothing).
    pub weight: f32,
}

impl LoadStep {
    /// Whether it can run in an episode of `samples`: a finite step that
    /// starts inside it. (The weight is checked by the supervisor's
    /// builder, `SupervisorConfig::with_cost_weight`.)
    ///
    /// ```
    /// use link_core::LoadStep;
    /// let step = LoadStep { from: 100, size: -8.0, weight: 2.5 };
    /// assert!(step.fits(200));
    /// assert!(!step.fits(100));
    /// assert!(!LoadStep { size: f32::NAN, ..step }.fits(200));
    /// ```
    pub fn fits(&self, samples: u32) -> bool {
        self.from < samples && self.size.is_finite()
    }
}

/// [`RunEpisode`] with a load step (protocol 5): on the wire the episode's
/// fields, then the step's, in place.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunLoadEpisode<'a> {
    /// The episode, as a [`RunEpisode`] states it.
    #[serde(borrow)]
    pub episode: RunEpisode<'a>,
    /// Its load step.
    pub load: LoadStep,
}
