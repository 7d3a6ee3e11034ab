//! What a run is scored against: the loop's stability map and its optimum
//! within the ranges, both under the loop's own settings.

use crate::LoopDefinition;
use crate::error::{Error, Result};
use sim::stability::{ClosedLoop, StabilityMap};
use sim::{Optimum, refine_optimum_from};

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

/// Grid points the optimum is refined from: one for an unconstrained loop
/// (the paper's reference), the best few under a robustness constraint.
const STARTS_UNDER_CONSTRAINT: usize = 5;

/// The optimum of `definition` within its ranges and constraint, refined
/// from the best of `map`'s points.
///
/// # Errors
/// No grid point meets the constraint.
pub fn optimum(
    sim: &sim::Simulator,
    definition: &LoopDefinition,
    map: &StabilityMap,
) -> Result<Optimum> {
    let starts = if definition.robustness.is_active() {
        STARTS_UNDER_CONSTRAINT
    } else {
        1
    };
    let starts: Vec<_> = map.best_points(starts).iter().map(|p| p.gains).collect();
    refine_optimum_from(
        sim,
        definition.case,
        &map.grid,
        &definition.robustness,
        &starts,
    )
    .ok_or(Error::NoFeasiblePoint)
}

impl Reference {
    /// Maps `definition`'s grid and refines its best point.
    ///
    /// # Errors
    /// [`crate::Error::Setup`], or an empty grid.
    pub fn new(definition: &LoopDefinition) -> Result<Self> {
        let sim = definition.evaluation().simulator()?;
        let map = StabilityMap::compute(
            &sim,
            definition.case,
            &definition.grid,
            &definition.robustness,
        );
        let optimum = optimum(&sim, definition, &map)?;
        Ok(Self {
            map,
            optimum,
            closed_loop: sim.closed_loop(),
        })
    }
}
