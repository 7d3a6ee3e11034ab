//! What a run is scored against: the loop's stability map and its optimum
//! within the ranges, both under the loop's own settings.

use crate::error::Result;
use crate::loop_file::LoopDefinition;
use sim::stability::{ClosedLoop, StabilityMap};
use sim::{Optimum, refine_optimum};

/// The stability map and the optimum of a loop (supervisor off).
#[derive(Clone, Debug)]
pub struct Reference {
    /// Every grid point of the loop's grid.
    pub map: StabilityMap,
    /// The best grid point refined by Nelder–Mead.
    pub optimum: Optimum,
    /// The exact sampled loop, for spectral radii and margins.
    pub closed_loop: ClosedLoop,
}

impl Reference {
    /// Maps `definition`'s grid and refines its best point.
    ///
    /// # Errors
    /// [`crate::Error::Setup`], or an empty grid.
    pub fn new(definition: &LoopDefinition) -> Result<Self> {
        let sim = definition.unsupervised().simulator()?;
        let map = StabilityMap::compute(&sim, definition.case, &definition.grid);
        let best = map
            .summary()
            .ok_or_else(|| crate::Error::invalid("the stability map's grid is empty"))?
            .grid_best;
        let optimum = refine_optimum(&sim, definition.case, &definition.grid, best.gains);
        Ok(Self {
            map,
            optimum,
            closed_loop: ClosedLoop::new(sim.discrete_model()),
        })
    }
}
