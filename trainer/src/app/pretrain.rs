//! A tuner's warm start on the plant's model identified from the baseline
//! episode: episodes that cost host time only, before the first episode on
//! the plant (docs/TRAINING.md, "Warm start on the identified model").

use crate::error::Result;
use crate::session::{Pretraining, pretrain};
use loop_file::LoopDefinition;
use sim::Episode;
use sim::identify::{Fit, Record, Structure, identify_among};
use tuners::Tuner;

/// The largest systematic error ([`systematic_nrmse`]) with which the
/// identified model may reproduce the baseline episode and still be trained
/// on: a model that misses the episode by more puts the tuner's start where
/// the plant's optimum is not (the suite's underdamped process: about 0.3;
/// the processes inside the fitted structures: below 0.02).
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
    let (fit, systematic) = match fit_baseline(baseline) {
        Ok(fitted) => fitted,
        Err(reason) => return Ok((tuner, Some(Pretraining::Skipped { reason }))),
    };
    let model = fit.model()?;
    let model_loop = definition.with_plant(model);
    let (mut tuner, wall_s) = pretrain(tuner, &model_loop, episodes)?;
    tuner.end_pretraining(baseline);
    Ok((
        tuner,
        Some(Pretraining::Ran {
            model: describe_fit(&fit),
            nrmse: fit.nrmse,
            systematic_nrmse: systematic,
            episodes,
            wall_s,
        }),
    ))
}

/// The best model fitted to `baseline`'s own `u, y` with its systematic
/// NRMSE ([`systematic_nrmse`]), or why there is none good enough (more
/// than [`MAX_NRMSE`]).
///
/// # Errors
/// The reason, in words.
pub fn fit_baseline(baseline: &Episode) -> std::result::Result<(Fit, f64), String> {
    let record = Record::from(baseline);
    let fit = match identify_among(&record, &Structure::PRIOR).map(|fits| fits.into_iter().next()) {
        Ok(Some(fit)) => fit,
        Ok(None) => return Err("no model fits the baseline episode".into()),
        Err(e) => return Err(format!("no model fits the baseline episode: {e}")),
    };
    let systematic = systematic_nrmse(&record.y, &fit.response);
    if systematic.is_nan() || systematic > MAX_NRMSE {
        return Err(format!(
            "the best fit ({}) misses the baseline episode by a systematic NRMSE of {systematic:.3}, more than {MAX_NRMSE}",
            fit.structure.name()
        ));
    }
    Ok((fit, systematic))
}

/// The closed-loop model the shield checks proposals on when
/// `[tuning] shield_model = "identified"`: the loop with the model fitted
/// to the baseline episode, as the controller sees it; and the fit, in
/// words.
///
/// # Errors
/// No model fits well enough: the shield would check against a model the
/// data does not support.
pub fn shield_model(
    definition: &LoopDefinition,
    baseline: &Episode,
) -> Result<(sim::Simulator, String)> {
    let (fit, _) = fit_baseline(baseline).map_err(|why| {
        crate::error::Error::invalid(format!(
            "[tuning] shield_model = \"identified\": {why}; use shield_model = \"given\" or a baseline episode that excites the plant more"
        ))
    })?;
    let simulator = definition.with_plant(fit.model()?).simulator()?;
    Ok((simulator, describe_fit(&fit)))
}

/// `fopdt: K 2.000, τ [10.00] s, θ 3.000 s`; `oscillatory: K 1.000, ω
/// 1.000 rad/s, ζ 0.200, θ 0.500 s`.
fn describe_fit(fit: &Fit) -> String {
    if let (sim::identify::Structure::Oscillatory, &[period, zeta]) =
        (fit.structure, fit.time_constants.as_slice())
    {
        return format!(
            "oscillatory: K {:.4}, ω {:.4} rad/s, ζ {zeta:.3}, θ {:.4} s",
            fit.gain,
            1.0 / period,
            fit.dead_time
        );
    }
    if let (sim::identify::Structure::SopdtZero, &[t1, t2, beta]) =
        (fit.structure, fit.time_constants.as_slice())
    {
        return format!(
            "sopdt-zero: K {:.4}, τ [{t1:.4}, {t2:.4}] s, β {beta:.4} s, θ {:.4} s",
            fit.gain, fit.dead_time
        );
    }
    let taus: Vec<String> = fit
        .time_constants
        .iter()
        .map(|t| format!("{t:.4}"))
        .collect();
    format!(
        "{}: K {:.4}, τ [{}] s, θ {:.4} s",
        fit.structure.name(),
        fit.gain,
        taus.join(", "),
        fit.dead_time
    )
}

/// The part of a fit's error `y − response` that is not white measurement
/// noise, relative to `y`'s spread like [`sim::identify::Fit::nrmse`]: the
/// residual's lag-one autocovariance estimates the variance of its smooth
/// part, to which white noise contributes nothing and a structural misfit
/// nearly all of its own. So a noisy episode of a well-fitted plant passes,
/// and an underdamped plant fitted by an overdamped model does not.
///
/// ```
/// use trainer::app::pretrain::systematic_nrmse;
/// let y: Vec<f64> = (0..200).map(|k| 1.0 - (-(k as f64) / 20.0).exp()).collect();
/// // Alternating ±0.02: white-like noise, no systematic error.
/// let noisy: Vec<f64> = y.iter().enumerate().map(|(k, v)| v + 0.02 * (-1f64).powi(k as i32)).collect();
/// assert_eq!(systematic_nrmse(&noisy, &y), 0.0);
/// // A gain 10 % off is systematic.
/// let off: Vec<f64> = y.iter().map(|v| 0.9 * v).collect();
/// assert!(systematic_nrmse(&y, &off) > 0.2);
/// ```
pub fn systematic_nrmse(y: &[f64], response: &[f64]) -> f64 {
    let n = y.len().min(response.len());
    if n < 2 {
        return f64::INFINITY;
    }
    let residual: Vec<f64> = y.iter().zip(response).map(|(a, b)| a - b).collect();
    let lag_one: f64 = residual.windows(2).map(|w| w[0] * w[1]).sum();
    let mean = y[..n].iter().sum::<f64>() / n as f64;
    let spread: f64 = y[..n].iter().map(|v| (v - mean).powi(2)).sum();
    if spread > 0.0 {
        (lag_one.max(0.0) / spread).sqrt()
    } else {
        f64::INFINITY
    }
}
