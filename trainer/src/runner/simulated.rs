//! Episodes in the simulator, on the loop's model.

use super::EpisodeRunner;
use crate::error::Result;
use crate::loop_file::LoopDefinition;
use pid_core::Gains;
use sim::{Episode, LoopSetup, Simulator};
use std::path::Path;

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

    /// `definition`'s loop — its `Δt`, step test, limits, supervisor and
    /// measurement noise — around the `[plant]` of the loop file `file`
    /// instead of the loop's model: a simulated process the tuner was not
    /// given (`--loop plant:FILE`). The file's other tables are not read
    /// into the loop; its model set, if any, is not the process's.
    ///
    /// # Errors
    /// [`crate::Error::Config`] for a file that does not read or has no
    /// `[plant]`; [`crate::Error::Setup`].
    pub fn on_plant(definition: &LoopDefinition, file: &Path) -> Result<Self> {
        let config = crate::TrainConfig::from_file(file, "default", definition.case)?;
        let spec = config.plant.ok_or_else(|| crate::Error::Config {
            path: file.to_path_buf(),
            message: "--loop plant: needs a [plant] table in the file".into(),
        })?;
        let model = spec.model().map_err(|e| crate::Error::Config {
            path: file.to_path_buf(),
            message: e.to_string(),
        })?;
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

impl EpisodeRunner for SimulatedLoop {
    fn run_episode(&mut self, gains: Gains) -> Result<Episode> {
        Ok(self.sim.episode(gains))
    }
}
