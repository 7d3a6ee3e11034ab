//! Tuning rules for a loop, each scored by its own episode.

use crate::app::tune::RobustJson;
use crate::error::Result;
use crate::report::ScoredGains;
use loop_file::LoopDefinition;
use pid_core::Gains;
use serde::Serialize;
use sim::{Reduction, Sopdt, classical_rule_values};

/// One tuning rule on the loop: its gains scored, or why it has none.
#[derive(Serialize, Clone, Debug)]
pub struct Rule {
    /// The rule's name (`baseline`, `amigo`, `simc_pi`, `imc_pid`, …).
    #[serde(skip)]
    pub name: &'static str,
    /// Its gains, their episode MSE (supervisor off) and, for a stable
    /// loop, its margins (an unstable loop has none that mean anything).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub scored: Option<ScoredGains>,
    /// Whether the exact sampled loop on the model is stable (`ρ < 1`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stable: Option<bool>,
    /// The worst case over the loop's model set, when it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustJson>,
    /// Whether the loop is stable on every model of the set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stable_on_set: Option<bool>,
    /// Why the rule gives no gains for this plant (e.g. a negative `τD`
    /// from a dead time beyond the rule's range).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Every rule that applies to the loop's plant, with its gains, episode
/// MSE (supervisor off), stability, margins, load-step IAE and noise gain: the baseline; AMIGO and
/// SIMC PI on the area-method reduction; and, for a second-order plant
/// `K/(a2 s² + a1 s + 1)`, the paper's Table 3, Ziegler–Nichols and SIMC
/// PID. A rule that gives no valid gains for the plant is reported with
/// its reason; the others are scored.
///
/// # Errors
/// The loop cannot be built.
pub fn rules(definition: &LoopDefinition) -> Result<Vec<Rule>> {
    let setup = &definition.setup;
    let b = setup.baseline;
    let mut named: Vec<(&'static str, [f64; 3])> = vec![(
        "baseline",
        [f64::from(b.kp()), f64::from(b.ti()), f64::from(b.td())],
    )];
    if let Some(reduction) = Reduction::of(&setup.model) {
        named.push(("amigo", reduction.amigo(setup.sample_time)));
        named.push(("simc_pi", reduction.simc_pi(setup.sample_time)));
    }
    if let Some(sopdt) = Sopdt::from_model(&setup.model) {
        named.extend(classical_rule_values(&Sopdt {
            gain: sopdt.gain.abs(),
            ..sopdt
        }));
    }
    let mut sim = definition.evaluation().simulator()?;
    let closed_loop = definition.closed_loop()?;
    Ok(named
        .into_iter()
        .map(|(name, [kp, ti, td])| {
            let gains = Gains::new(kp as f32, ti as f32, td as f32)
                .map_err(crate::Error::from)
                .and_then(|g| {
                    loop_file::check_gains_fit(setup, g)
                        .map(|()| g)
                        .map_err(crate::Error::from)
                });
            match gains {
                Ok(gains) => {
                    let mse = sim.unsupervised_outcome(gains).mse();
                    let mut scored = ScoredGains::rated(gains, mse, &closed_loop);
                    let stable = closed_loop.spectral_radius(gains) < 1.0;
                    if !stable {
                        scored.robustness = None;
                    }
                    let robust = RobustJson::of(definition, &closed_loop, gains);
                    // Stable loops only: an unstable one has no recovery.
                    let scored = scored.all_day(definition, &closed_loop).unwrap_or(scored);
                    Rule {
                        name,
                        scored: Some(scored),
                        stable: Some(stable),
                        stable_on_set: robust.as_ref().map(|r| r.worst_spectral_radius < 1.0),
                        robust,
                        error: None,
                    }
                }
                Err(e) => Rule {
                    name,
                    scored: None,
                    stable: None,
                    robust: None,
                    stable_on_set: None,
                    error: Some(format!("[{kp:.4e}, {ti:.4e}, {td:.4e}]: {e}")),
                },
            }
        })
        .collect())
}
