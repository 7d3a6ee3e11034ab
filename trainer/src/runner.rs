//! The seam between a tuner and the loop it tunes: "run one episode with
//! these gains and report what happened". The simulator is one runner; a
//! device link is another.

use crate::error::Result;
use crate::loop_file::LoopDefinition;
use pid_core::Gains;
use sim::{Episode, Simulator};

/// Runs closed-loop step tests under the loop's supervisor.
pub trait EpisodeRunner {
    /// One episode from rest with `gains`: the trajectories, the
    /// supervisor's record, the explored and implemented gains, the metrics.
    ///
    /// # Errors
    /// The episode could not be run (a lost link, a refused table).
    fn run_episode(&mut self, gains: Gains) -> Result<Episode>;
}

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
