//! How the loop's supervisor rule treats every grid gain set: each point's
//! supervised episode, noise-free, against its exact stability verdict and
//! its own unsupervised cost (docs/SEMANTICS.md §5, `map --rule`).

use crate::error::Result;
use loop_file::LoopDefinition;
use pid_core::Gains;
use rayon::prelude::*;
use serde::Serialize;
use sim::LoopSetup;
use sim::stability::StabilityMap;

/// A stable gain set counts as good when its own unsupervised MSE is at
/// most this multiple of the baseline's: the rule should leave those alone.
pub const GOOD_FACTOR: f32 = 1.5;

/// What the rule did over the grid (`map.json`'s `rule_audit`).
#[derive(Serialize, Clone, Debug)]
pub struct RuleAudit {
    /// The rule.
    pub rule: &'static str,
    /// The switch threshold `λ·R_bmk` on the MSE scale.
    pub threshold: f32,
    /// Grid points with `ρ ≥ 1`.
    pub unstable: usize,
    /// Of those, the ones whose supervised episode never switched.
    pub unstable_never_switched: usize,
    /// Stable grid points whose own MSE is within [`GOOD_FACTOR`] × the
    /// baseline's.
    pub good_stable: usize,
    /// Of those, the ones the rule switched.
    pub good_stable_switched: usize,
    /// Stable grid points the rule switched, good or not.
    pub stable_switched: usize,
    /// The worst supervised episode over the grid: its MSE and gains.
    pub worst_supervised_mse: f32,
    /// Its gains.
    pub worst_supervised: [f32; 3],
    /// Grid points whose episode ended past the threshold without a check
    /// left to switch it (the last sample's blind spot), reported failed.
    pub failed_unswitched: usize,
    /// The unstable gain sets the rule never switched (for the figure).
    #[serde(skip)]
    pub never_switched: Vec<Gains>,
}

#[derive(Clone, Copy)]
struct Verdict {
    switched: bool,
    failed: bool,
    mse: f32,
}

/// Runs every point of `map` supervised under `definition`'s rule.
///
/// # Errors
/// The loop cannot be built.
pub fn audit(definition: &LoopDefinition, map: &StabilityMap) -> Result<RuleAudit> {
    let setup = LoopSetup {
        supervised: true,
        noise: None,
        ..definition.setup.clone()
    };
    let sim = sim::Simulator::new(setup)?;
    let verdicts: Vec<Verdict> = map
        .points
        .par_iter()
        .map_init(
            || sim.clone(),
            |sim, point| {
                let outcome = sim.outcome(point.gains);
                Verdict {
                    switched: outcome.record.switched_at.is_some(),
                    failed: outcome.record.failed,
                    mse: outcome.mse(),
                }
            },
        )
        .collect();
    let good = GOOD_FACTOR * definition.baseline_mse;
    let mut audit = RuleAudit {
        rule: definition.setup.rule.name(),
        threshold: sim.threshold(),
        unstable: 0,
        unstable_never_switched: 0,
        good_stable: 0,
        good_stable_switched: 0,
        stable_switched: 0,
        worst_supervised_mse: 0.0,
        worst_supervised: [0.0; 3],
        failed_unswitched: 0,
        never_switched: Vec::new(),
    };
    for (point, v) in map.points.iter().zip(&verdicts) {
        if point.exact_unstable {
            audit.unstable += 1;
            if !v.switched {
                audit.unstable_never_switched += 1;
                audit.never_switched.push(point.gains);
            }
        } else {
            audit.stable_switched += usize::from(v.switched);
            if point.mse <= good {
                audit.good_stable += 1;
                audit.good_stable_switched += usize::from(v.switched);
            }
        }
        audit.failed_unswitched += usize::from(v.failed && !v.switched);
        if v.mse > audit.worst_supervised_mse {
            let g = point.gains;
            audit.worst_supervised_mse = v.mse;
            audit.worst_supervised = [g.kp(), g.ti(), g.td()];
        }
    }
    Ok(audit)
}
