//! Episodes in the simulator, on the loop's model.

use super::EpisodeRunner;
use crate::error::Result;
use crate::loop_file::LoopDefinition;
use pid_core::Gains;
use sim::{Episode, Simulator};

/// The loop's model as the plant: episodes in the simulator.
///
/// ```
/// use trainer::runner::{EpisodeRunner, SimulatedLoop};
/// let definition = trainer::TrainConfig::preset("default", sim::Case::Two)?.loop_definition()?;
/// let mut runner = SimulatedLoop::new(&definition)?;
/// let episode = runner.run_episode(definition.setup.baseline)?;
/// assert_eq!(episode.y.len(), 200);
/// # Ok::<(), trainer::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct SimulatedLoop {
    sim: Simulator,
}

impl SimulatedLoop {
    /// The simulator of `definition`.
    ///
    /// # Errors
    /// [`crate::Error::Setup`].
    pub fn new(definition: &LoopDefinition) -> Result<Self> {
        Ok(Self {
            sim: definition.simulator()?,
        })
    }

    /// The simulator, e.g. to change the plant between episodes.
    pub fn simulator_mut(&mut self) -> &mut Simulator {
        &mut self.sim
    }
}

impl EpisodeRunner for SimulatedLoop {
    fn run_episode(&mut self, gains: Gains) -> Result<Episode> {
        Ok(self.sim.episode(gains))
    }
}
