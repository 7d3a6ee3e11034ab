//! Tuning rules for a loop, each scored by its own episode.

use crate::error::Result;
use crate::json::ScoredGains;
use crate::loop_file::LoopDefinition;
use pid_core::Gains;
use sim::{Reduction, Sopdt, classical_rules};

/// Every rule that applies to the loop's plant, with its gains, episode
/// MSE (supervisor off) and margins: the baseline; AMIGO and SIMC PI on the area-method
/// reduction; and, for a second-order plant `K/(a2 s² + a1 s + 1)`, the
/// paper's Table 3, Ziegler–Nichols and SIMC PID.
///
/// # Errors
/// The loop cannot be built, or a rule gives invalid gains.
pub fn rules(definition: &LoopDefinition) -> Result<Vec<(&'static str, ScoredGains)>> {
    let setup = &definition.setup;
    let mut named: Vec<(&'static str, Gains)> = vec![("baseline", setup.baseline)];
    if let Some(reduction) = Reduction::of(&setup.model) {
        for (name, [kp, ti, td]) in [
            ("amigo", reduction.amigo(setup.sample_time)),
            ("simc_pi", reduction.simc_pi(setup.sample_time)),
        ] {
            named.push((name, Gains::new(kp as f32, ti as f32, td as f32)?));
        }
    }
    if let Some(sopdt) = Sopdt::from_model(&setup.model) {
        named.extend(classical_rules(&Sopdt {
            gain: sopdt.gain.abs(),
            ..sopdt
        })?);
    }
    let mut sim = definition.evaluation().simulator()?;
    let closed_loop = definition.closed_loop()?;
    Ok(named
        .into_iter()
        .map(|(name, gains)| {
            let mse = sim.unsupervised_outcome(gains).mse();
            (name, ScoredGains::rated(gains, mse, &closed_loop))
        })
        .collect())
}
