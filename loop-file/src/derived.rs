//! What a loop with `[plant]` derives from its plant when the file leaves
//! it out (docs/LOOP.md, "What is derived, and how").

use super::TuningKeys;
use crate::KeyError;
use pid_core::{Gains, ParamRange, ParamRanges};
use sim::{Case, Direction, PlantModel, Reduction};

/// `Ms` bound of a loop with `[plant]` when `[tuning] max_ms` is not given:
/// `Ms ≤ 2` guarantees a gain margin of at least 6 dB and a phase margin of
/// at least 29°, the classical robustness bound; the MSE optimum alone has
/// `Ms` near 4 on typical loops (docs/LOOP.md).
pub const DEFAULT_MAX_MS: f64 = 2.0;

/// `R_bmk` as a multiple of the baseline's own episode MSE, when neither
/// the file nor a flag gives it: between the multiples the paper's fixed
/// benchmark is of its two cases' baselines (docs/LOOP.md).
pub const DEFAULT_R_BMK_FACTOR: f32 = 1.5;

/// Derived ranges span `[0, RANGE_FACTOR × baseline]` on each axis: the
/// AMIGO baseline aims at robustness, and the MSE optimum lies well above
/// its gains (docs/LOOP.md).
pub const RANGE_FACTOR: f32 = 5.0;

/// Grid intervals per axis of a derived loop's map (the paper's grid is
/// its step of 0.2).
pub const GRID_DIVISIONS: u32 = 40;

/// Episode length of a derived loop: this many residence times `T + L` of
/// the plant's reduction (or dead time plus slowest decay time, if longer),
/// within [`MIN_DERIVED_SAMPLES`, `MAX_DERIVED_SAMPLES`].
pub const EPISODE_RESIDENCE_TIMES: f64 = 10.0;
/// Fewest samples a derived episode length takes.
pub const MIN_DERIVED_SAMPLES: u32 = 100;
/// Most samples a derived episode length takes.
pub const MAX_DERIVED_SAMPLES: u32 = 20_000;

/// The shield's bound `ρ_max` on the spectral radius, from `[tuning]`:
/// `None` when off (the paper's loop unless asked, or
/// `require_stability = false`), 1 for stability alone, else
/// `1 − shield_margin`, by default `max(e^{−1/(10T)}, (1 + ρ_b)/2)`, and
/// `max(e^{−1/T}, (1 + ρ_b)/2)` when the shield checks an identified model.
///
/// Why that default: every admitted mode decays by at least a factor `e`
/// within ten episodes of `T` samples, so no admitted gain set sits on the
/// unit circle, where a model in finite precision cannot tell stable from
/// unstable and an episode shows nothing either way. A tighter bound binds
/// on benign slow modes (the integrating example's optimum, a slow integral
/// with `ρ` = 0.9983 at `T` = 300, would be refused by `e^{−1/T}`), and
/// model error is the `Ms` bound's job. A baseline slower than that (`ρ_b`)
/// is the user's own, so the bound admits it with half its distance to
/// instability to spare.
pub(super) fn shield_bound(
    tuning: &TuningKeys,
    paper: bool,
    samples: u32,
    baseline_rho: f64,
) -> Result<Option<f64>, KeyError> {
    // On an identified model the margin must also cover the model's error:
    // one decay by `e` per episode (measured: docs/LOOP.md, the shield).
    let identified = tuning.shield_model.as_deref() == Some("identified");
    let decays_per_episode = if identified { 1.0 } else { 0.1 };
    let stability = tuning.require_stability.unwrap_or(!paper);
    let shield = tuning
        .shield
        .unwrap_or(stability && !paper || tuning.shield_margin.is_some());
    if shield && tuning.require_stability == Some(false) {
        return Err(KeyError::at_odds(
            "tuning.shield",
            "contradicts 'tuning.require_stability = false': the shield requires stability",
        ));
    }
    if !shield {
        return Ok(stability.then_some(1.0));
    }
    let Some(margin) = tuning.shield_margin else {
        let visible_decay = (-decays_per_episode / f64::from(samples.max(1))).exp();
        let baseline = if baseline_rho < 1.0 {
            0.5 * (1.0 + baseline_rho)
        } else {
            0.0
        };
        return Ok(Some(visible_decay.max(baseline)));
    };
    if !(margin.is_finite() && margin > 0.0 && margin < 1.0) {
        return Err(KeyError::limit("tuning.shield_margin", "lie in (0, 1)"));
    }
    let bound = 1.0 - margin;
    if baseline_rho >= bound {
        return Err(KeyError::at_odds(
            "tuning.shield_margin",
            format!(
                "= {margin} refuses the baseline itself (spectral radius {baseline_rho:.4}): use \
                 less than {:.4}",
                1.0 - baseline_rho
            ),
        ));
    }
    Ok(Some(bound))
}

/// Reverse action for a plant of negative low-frequency gain.
pub(super) fn auto_direction(model: &PlantModel) -> Direction {
    if model.low_frequency_sign() < 0.0 {
        Direction::Reverse
    } else {
        Direction::Direct
    }
}

/// `[0, RANGE_FACTOR ×]` the baseline on each axis; in Case 1, which
/// couples `τD = 2τI/3`, `τD` up to `2/3` of the `τI` range; for a PI
/// baseline (`τD0 = 0`) up to its `τI`.
pub(super) fn derived_ranges(baseline: Gains, case: Case) -> ParamRanges {
    let upto = |v: f32| ParamRange {
        min: 0.0,
        max: RANGE_FACTOR * v,
    };
    let ti = upto(baseline.ti());
    let td_max = match case {
        Case::One => (RANGE_FACTOR * baseline.td()).max(2.0 * ti.max / 3.0),
        Case::Two if baseline.td() == 0.0 => baseline.ti(),
        Case::Two => RANGE_FACTOR * baseline.td(),
    };
    ParamRanges {
        kp: upto(baseline.kp()),
        ti,
        td: ParamRange {
            min: 0.0,
            max: td_max,
        },
    }
}

pub(super) fn derived_samples(model: &PlantModel, sample_time: f64) -> u32 {
    // The residence time, or for a lightly damped plant (whose residence
    // time is short though it rings long) the dead time plus its slowest
    // pole's decay time, whichever is longer.
    let reduction = Reduction::of(model).map_or(model.dead_time(), |r| r.time_scale());
    let slowest = model
        .without_integrators()
        .poles()
        .iter()
        .filter(|p| p.re < 0.0)
        .map(|p| -1.0 / p.re)
        .fold(0.0, f64::max);
    let time_scale = reduction.max(model.dead_time() + slowest);
    let samples = (EPISODE_RESIDENCE_TIMES * time_scale / sample_time).ceil();
    (samples as u32).clamp(MIN_DERIVED_SAMPLES, MAX_DERIVED_SAMPLES)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Reason;

    fn keys(shield: Option<bool>, margin: Option<f64>, stability: Option<bool>) -> TuningKeys {
        TuningKeys {
            shield,
            shield_margin: margin,
            require_stability: stability,
            ..TuningKeys::default()
        }
    }

    #[test]
    fn the_shield_is_on_for_plant_loops_and_asked_for_in_the_papers() {
        let plant = shield_bound(&keys(None, None, None), false, 200, 0.5).unwrap();
        assert_eq!(plant, Some((-0.1f64 / 200.0).exp()));
        let identified = TuningKeys {
            shield_model: Some("identified".into()),
            ..keys(None, None, None)
        };
        let wider = shield_bound(&identified, false, 200, 0.5).unwrap();
        assert_eq!(wider, Some((-1.0f64 / 200.0).exp()));
        assert_eq!(
            shield_bound(&keys(None, None, None), true, 200, 0.99).unwrap(),
            None
        );
        let paper = shield_bound(&keys(Some(true), None, None), true, 200, 0.9905).unwrap();
        assert_eq!(paper, Some((-0.1f64 / 200.0).exp()));
        // Off, stability alone; off entirely.
        let stable = shield_bound(&keys(Some(false), None, None), false, 200, 0.5).unwrap();
        assert_eq!(stable, Some(1.0));
        let none = shield_bound(&keys(None, None, Some(false)), false, 200, 0.5).unwrap();
        assert_eq!(none, None);
    }

    #[test]
    fn the_default_bound_admits_a_slow_baseline() {
        let bound = shield_bound(&keys(Some(true), None, None), true, 10, 0.999)
            .unwrap()
            .unwrap();
        assert!(0.999 < bound && bound < 1.0, "{bound}");
    }

    #[test]
    fn a_given_margin_is_checked_before_any_work() {
        let m = |margin| shield_bound(&keys(None, Some(margin), None), true, 200, 0.9905);
        assert_eq!(m(0.005).unwrap(), Some(0.995));
        for bad in [0.0, 1.0, -0.1, f64::NAN] {
            let e = m(bad).unwrap_err();
            assert_eq!(e.key, "tuning.shield_margin", "{bad}");
            assert!(
                matches!(&e.reason, Reason::OutOfRange { limit, .. } if limit.contains("(0, 1)")),
                "{bad}: {e}"
            );
        }
        let e = m(0.01).unwrap_err();
        assert_eq!(e.key, "tuning.shield_margin");
        assert!(e.to_string().contains("refuses the baseline"), "{e}");
        let contradiction = shield_bound(&keys(Some(true), None, Some(false)), false, 200, 0.5);
        let e = contradiction.unwrap_err();
        assert_eq!(e.key, "tuning.shield");
        assert!(e.to_string().contains("contradicts"), "{e}");
    }
}
