//! Which limit decides the final gains: a `[ranges]` bound they sit on, or
//! a robustness bound (`max_ms`, the margins) they meet with equality; and
//! what it costs — the optimum on the model with that one bound widened 2×.

use loop_file::Reference;
use loop_file::{GRID_DIVISIONS, LoopDefinition};
use pid_core::{Gains, ParamRange};
use serde::Serialize;
use sim::stability::GridSpec;

/// Within this fraction of a range's width, gains lie on its bound.
pub const ON_RANGE_BOUND: f32 = 0.005;

/// Within this fraction of a robustness bound, the bound is met with
/// equality (the projection's bisection ends within 2⁻¹² of the edge).
pub const ON_ROBUSTNESS_BOUND: f64 = 0.01;

/// One limit the final gains sit on.
#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct ActiveConstraint {
    /// `kp_max`, `ti_min`, …, `ms`, `phase_margin`, `gain_margin`.
    pub name: &'static str,
    /// The key that sets it.
    pub key: &'static str,
    /// The bound.
    pub bound: f64,
    /// The optimum's MSE on the model with this bound widened 2× (the
    /// range's width doubled on that side; `Ms − 1`, the margins halved):
    /// what the limit costs. `None` when that loop could not be mapped.
    pub widened_optimum_mse: Option<f32>,
}

/// The limits `gains` sit on in `definition`'s loop, whose exact closed
/// loop (with its model set) is `closed_loop`, each with its cost (none
/// for a widened loop that cannot be mapped).
pub fn active_constraints(
    definition: &LoopDefinition,
    closed_loop: &sim::stability::ClosedLoop,
    gains: Gains,
) -> Vec<ActiveConstraint> {
    let mut active = Vec::new();
    let r = definition.ranges;
    let axes: [(&str, &str, &str, ParamRange, f32); 3] = [
        ("kp_min", "kp_max", "ranges.kp", r.kp, gains.kp()),
        ("ti_min", "ti_max", "ranges.ti", r.ti, gains.ti()),
        ("td_min", "td_max", "ranges.td", r.td, gains.td()),
    ];
    // Case 1 couples τD to τI: its range is not a limit of its own.
    let dims = definition.case.dims();
    for (k, &(low, high, key, range, value)) in axes.iter().enumerate().take(dims) {
        let width = range.max - range.min;
        if width <= 0.0 {
            continue;
        }
        for (name, bound, at_bound) in [
            (
                low,
                range.min,
                value - range.min <= ON_RANGE_BOUND * width && range.min > 0.0,
            ),
            (high, range.max, range.max - value <= ON_RANGE_BOUND * width),
        ] {
            if !at_bound {
                continue;
            }
            let mut widened = definition.clone();
            let mut ranges = widened.ranges;
            let axis = match k {
                0 => &mut ranges.kp,
                1 => &mut ranges.ti,
                _ => &mut ranges.td,
            };
            if name.ends_with("max") {
                axis.max += width;
            } else {
                axis.min = (axis.min - width).max(0.0);
            }
            widened.ranges = ranges;
            widened.grid = GridSpec::divided(ranges, GRID_DIVISIONS);
            active.push(ActiveConstraint {
                name,
                key,
                bound: f64::from(bound),
                widened_optimum_mse: Reference::new(&widened).ok().map(|r| r.optimum.mse),
            });
        }
    }
    let robustness = definition.robustness;
    let worst = closed_loop.worst_case(gains);
    let mut widen = |name: &'static str,
                     key: &'static str,
                     bound: f64,
                     relax: &dyn Fn(&mut sim::stability::Robustness)| {
        let mut widened = definition.clone();
        relax(&mut widened.robustness);
        active.push(ActiveConstraint {
            name,
            key,
            bound,
            widened_optimum_mse: Reference::new(&widened).ok().map(|r| r.optimum.mse),
        });
    };
    if let Some(ms) = robustness.max_ms
        && worst.max_sensitivity >= ms * (1.0 - ON_ROBUSTNESS_BOUND)
    {
        widen("ms", "tuning.max_ms", ms, &|r| {
            r.max_ms = Some(1.0 + 2.0 * (ms - 1.0))
        });
    }
    if let (Some(pm), Some(have)) = (robustness.min_phase_margin_deg, worst.phase_margin_deg)
        && have <= pm * (1.0 + ON_ROBUSTNESS_BOUND)
    {
        widen("phase_margin", "tuning.min_phase_margin", pm, &|r| {
            r.min_phase_margin_deg = Some(pm / 2.0);
        });
    }
    if let (Some(gm), Some(have)) = (robustness.min_gain_margin_db, worst.gain_margin_db)
        && have <= gm * (1.0 + ON_ROBUSTNESS_BOUND)
    {
        widen("gain_margin", "tuning.min_gain_margin", gm, &|r| {
            r.min_gain_margin_db = Some(gm / 2.0);
        });
    }
    active
}
