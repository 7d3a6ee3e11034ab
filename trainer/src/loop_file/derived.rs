//! What a loop with `[plant]` derives from its plant when the file leaves
//! it out (docs/LOOP.md, "What is derived, and how").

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
