//! The stability map of a loop: every grid point's episode and exact test,
//! the best point, the refined optimum, as CSV, PNG and JSON.

use super::switch_rule_audit::{RuleAudit, audit};
use crate::error::{Error, Result};
use crate::fs::{atomically, create_dir, write_file};
use crate::plot::palette;
use crate::plot::{MapFigure, map_figure};
use crate::report::{self, ScoredGains};
use loop_file::LoopDefinition;
use serde::Serialize;
use sim::stability::{GridSpec, StabilityMap};
use std::path::Path;
use std::time::Instant;

/// `map.json`.
#[derive(Serialize, Debug)]
pub struct MapReport {
    /// 1 or 2.
    pub case: u8,
    /// Grid step of the `Kp`, `τI` and `τD` axes.
    pub steps: [f32; 3],
    /// Grid points.
    pub points: usize,
    /// Cost bound of the paper's rule (`R_bmk`).
    pub heuristic_threshold: f32,
    /// Fraction unstable by the paper's rule.
    pub heuristic_unstable_fraction: f64,
    /// Fraction unstable by the spectral radius.
    pub exact_unstable_fraction: f64,
    /// `Ms` bound of the robustness constraint, if any.
    pub max_ms: Option<f64>,
    /// Fraction outside the robustness constraint (unstable included).
    pub robustness_violation_fraction: f64,
    /// The grid point of least MSE.
    pub grid_best: ScoredGains,
    /// It, refined.
    pub optimum: ScoredGains,
    /// The optimum's spectral radius.
    pub optimum_spectral_radius: f64,
    /// The optimum's worst case over the loop's model set (absent without
    /// one): the map's admissible points and its optimum hold on every
    /// model of it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimum_robust: Option<crate::app::tune::RobustJson>,
    /// The baseline's worst case over the model set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline_robust: Option<crate::app::tune::RobustJson>,
    /// The loop's baseline.
    pub baseline: ScoredGains,
    /// Its spectral radius.
    pub baseline_spectral_radius: f64,
    /// Wall time of the map itself (all grid episodes and exact tests).
    pub wall_s: f64,
    /// Wall time of the local refinement of the optimum.
    pub optimum_wall_s: f64,
    /// Every grid point's supervised episode under the loop's rule.
    pub rule_audit: RuleAudit,
    /// Wall time of that audit.
    pub rule_audit_wall_s: f64,
}

#[derive(Serialize)]
struct Row {
    kp: f32,
    ti: f32,
    td: f32,
    mse: f32,
    peak: f32,
    heuristic_unstable: bool,
    exact_unstable: bool,
    violates_robustness: bool,
}

/// Maps `definition` on `grid` (its own grid unless given), writes
/// `map.csv`, `map.png` and `map.json` into `out`.
///
/// # Errors
/// The loop cannot be built, the grid is empty, or a file cannot be written.
pub fn map(definition: &LoopDefinition, grid: Option<GridSpec>, out: &Path) -> Result<MapReport> {
    create_dir(out)?;
    let grid = grid.unwrap_or(definition.grid);
    let case = definition.case;
    let sim = definition.evaluation().simulator()?;
    let started = Instant::now();
    let map = StabilityMap::compute(&sim, case, &grid, &definition.robustness);
    let wall_s = started.elapsed().as_secs_f64();
    let summary = map.summary().ok_or_else(|| {
        Error::invalid(
            "no grid point meets the robustness constraint ([tuning]): widen [ranges] or relax it",
        )
    })?;
    let started = Instant::now();
    let optimum = loop_file::optimum(&sim, definition, &map)?;
    let optimum_wall_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let rule_audit = audit(definition, &map)?;
    let rule_audit_wall_s = started.elapsed().as_secs_f64();
    let closed_loop = sim.closed_loop();
    let baseline = definition.setup.baseline;
    let never_switched = rule_audit.never_switched.clone();
    let report = MapReport {
        case: case.number(),
        steps: grid.steps,
        points: map.points.len(),
        heuristic_threshold: sim.benchmark_mse(),
        heuristic_unstable_fraction: summary.heuristic_unstable_fraction,
        exact_unstable_fraction: summary.exact_unstable_fraction,
        max_ms: definition.robustness.max_ms,
        robustness_violation_fraction: summary.robustness_violation_fraction,
        grid_best: ScoredGains::rated(summary.grid_best.gains, summary.grid_best.mse, &closed_loop)
            .all_day(definition, &closed_loop)?,
        optimum: ScoredGains::rated(optimum.gains, optimum.mse, &closed_loop)
            .all_day(definition, &closed_loop)?,
        optimum_spectral_radius: closed_loop.spectral_radius(optimum.gains),
        optimum_robust: crate::app::tune::RobustJson::of(definition, &closed_loop, optimum.gains),
        baseline_robust: crate::app::tune::RobustJson::of(definition, &closed_loop, baseline),
        baseline: ScoredGains::rated(baseline, definition.baseline_mse, &closed_loop)
            .all_day(definition, &closed_loop)?,
        baseline_spectral_radius: definition.baseline_spectral_radius,
        wall_s,
        optimum_wall_s,
        rule_audit,
        rule_audit_wall_s,
    };
    write_csv(&map, &out.join("map.csv"))?;
    let figure = MapFigure {
        title: format!(
            "Stability map, case {}: unstable {:.1} % by the paper's rule, {:.1} % by ρ ≥ 1",
            case.number(),
            100.0 * summary.heuristic_unstable_fraction,
            100.0 * summary.exact_unstable_fraction
        ),
        case,
        grid,
        heuristic_threshold: map.threshold,
        points: &map.points,
        markers: vec![
            (
                format!(
                    "baseline [{:.2}, {:.2}, {:.2}] (ρ = {:.3})",
                    baseline.kp(),
                    baseline.ti(),
                    baseline.td(),
                    report.baseline_spectral_radius
                ),
                baseline,
                palette::BLUE,
            ),
            (
                format!(
                    "optimum [{:.2}, {:.2}, {:.2}], MSE {:.3}",
                    optimum.gains.kp(),
                    optimum.gains.ti(),
                    optimum.gains.td(),
                    optimum.mse
                ),
                optimum.gains,
                palette::GREEN,
            ),
        ],
        clouds: vec![(
            format!(
                "ρ ≥ 1, never switched by the {} rule ({})",
                report.rule_audit.rule,
                never_switched.len()
            ),
            never_switched,
            palette::RED,
        )],
    };
    atomically(&out.join("map.png"), |path| Ok(map_figure(path, &figure)?))?;
    write_file(
        &out.join("map.json"),
        report::to_string(&report)?.as_bytes(),
    )?;
    Ok(report)
}

fn write_csv(map: &StabilityMap, path: &Path) -> Result<()> {
    let fail = |e: csv::Error| Error::Csv {
        path: path.to_path_buf(),
        source: e,
    };
    atomically(path, |temporary| {
        let mut csv = csv::Writer::from_path(temporary).map_err(fail)?;
        for p in &map.points {
            csv.serialize(Row {
                kp: p.gains.kp(),
                ti: p.gains.ti(),
                td: p.gains.td(),
                mse: p.mse,
                peak: p.peak,
                heuristic_unstable: p.heuristic_unstable,
                exact_unstable: p.exact_unstable,
                violates_robustness: p.violates_robustness,
            })
            .map_err(fail)?;
        }
        csv.flush().map_err(|e| fail(e.into()))
    })
}
