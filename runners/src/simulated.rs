//! Episodes in the simulator, on the loop's model.

use crate::EpisodeRunner;
use crate::error::Result;
use loop_file::LoopDefinition;
use pid_core::Gains;
use sim::{Episode, LoopSetup, PlantModel, Simulator};

/// The loop's model as the plant: episodes in the simulator.
///
/// ```
/// use runners::{EpisodeRunner, SimulatedRunner};
/// // The paper's loop, Case 2.
/// let definition = loop_file::LoopFile::default().resolve(sim::Case::Two)?;
/// let mut runner = SimulatedRunner::new(&definition)?;
/// let episode = runner.run_episode(definition.setup.baseline)?;
/// assert_eq!(episode.y.len(), 200);
/// # Ok::<(), runners::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct SimulatedRunner {
    sim: Simulator,
}

impl SimulatedRunner {
    /// The simulator of `definition`.
    ///
    /// # Errors
    /// [`crate::Error::Setup`].
    pub fn new(definition: &LoopDefinition) -> Result<Self> {
        Ok(Self {
            sim: definition.simulator()?,
        })
    }

    /// `definition`'s loop — its `Δt`, step test, limits, supervisor and
    /// measurement noise — around `model` instead of the loop's own: a
    /// simulated process the tuner was not given (`--loop plant:FILE`, the
    /// `[plant]` of another loop file). The loop's model set, if any, is
    /// not the process's.
    ///
    /// # Errors
    /// [`crate::Error::Setup`].
    pub fn on_plant(definition: &LoopDefinition, model: PlantModel) -> Result<Self> {
        let setup = LoopSetup {
            model,
            model_set: Vec::new(),
            ..definition.setup.clone()
        };
        Ok(Self {
            sim: Simulator::new(setup)?,
        })
    }

    /// The simulator, e.g. to change the plant between episodes.
    pub fn simulator_mut(&mut self) -> &mut Simulator {
        &mut self.sim
    }
}

impl EpisodeRunner for SimulatedRunner {
    fn run_episode(&mut self, gains: Gains) -> Result<Episode> {
        Ok(self.sim.episode(gains))
    }
}
