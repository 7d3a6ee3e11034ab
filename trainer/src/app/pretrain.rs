//! A tuner's warm start on the plant's model identified from the baseline
//! episode: episodes that cost host time only, before the first episode on
//! the plant (docs/TRAINING.md, "Warm start on the identified model").

use crate::error::Result;
use crate::loop_file::{LoopDefinition, describe_model};
use crate::session::{Pretraining, pretrain};
use crate::tuner::Tuner;
use sim::Episode;
use sim::identify::{Record, identify};

/// The largest error (NRMSE, relative to the output's range) with which the
/// identified model may reproduce the baseline episode and still be trained
/// on: a model that misses the episode by more puts the tuner's start where
/// the plant's optimum is not (the suite's underdamped process: 0.32).
pub const MAX_NRMSE: f64 = 0.05;

/// `tuner` after `episodes` episodes on the model identified from
/// `baseline`, the plant's baseline episode, in `definition`'s loop; the
/// tuner unchanged when `episodes` is 0 (no report) or no model fits well
/// enough (reported as skipped, with why).
///
/// # Errors
/// As [`pretrain`].
pub fn on_identified_model<T: Tuner>(
    tuner: T,
    episodes: usize,
    definition: &LoopDefinition,
    baseline: &Episode,
) -> Result<(T, Option<Pretraining>)> {
    if episodes == 0 {
        return Ok((tuner, None));
    }
    let skipped = |reason: String| Some(Pretraining::Skipped { reason });
    let fit = match identify(&Record::from(baseline)) {
        Ok(fits) => fits.into_iter().next(),
        Err(e) => {
            return Ok((
                tuner,
                skipped(format!("no model fits the baseline episode: {e}")),
            ));
        }
    };
    let Some(fit) = fit.filter(|f| f.nrmse <= MAX_NRMSE) else {
        return Ok((
            tuner,
            skipped(format!(
                "no model reproduces the baseline episode within NRMSE {MAX_NRMSE}"
            )),
        ));
    };
    let model = fit.model()?;
    let model_loop = definition.with_plant(model.clone());
    let (mut tuner, wall_s) = pretrain(tuner, &model_loop, episodes)?;
    tuner.end_pretraining(baseline);
    Ok((
        tuner,
        Some(Pretraining::Ran {
            model: format!("{}: {}", fit.structure.name(), describe_model(&model)),
            nrmse: fit.nrmse,
            episodes,
            wall_s,
        }),
    ))
}
