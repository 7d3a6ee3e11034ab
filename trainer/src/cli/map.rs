//! `pidtune map`: the stability map of a case, with both criteria.

use super::{create_dir, paper_setup, parse_case, write};
use crate::json::{self, ScoredGains};
use crate::plot::{MapFigure, map_figure};
use plotters::style::RGBColor;
use serde::Serialize;
use sim::stability::{ClosedLoop, StabilityMap};
use sim::{Case, Simulator, paper_baseline, refine_optimum};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// 1: (Kp, τI) with τD = 2τI/3, u ∈ [0, 100]; 2: (Kp, τI, τD), u ∈ [−20, 100].
    #[arg(long, default_value = "1", value_parser = parse_case)]
    case: Case,
    /// Grid step of every parameter.
    #[arg(long, default_value_t = 0.2)]
    step: f32,
    /// Plant gain K.
    #[arg(long, default_value_t = 0.3, allow_hyphen_values = true)]
    plant_gain: f64,
    /// Directory for map.csv, map.png and map.json (default: runs/map-case<N>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Summary {
    case: u8,
    step: f32,
    points: usize,
    heuristic_unstable_fraction: f64,
    exact_unstable_fraction: f64,
    grid_best: ScoredGains,
    optimum: ScoredGains,
    optimum_spectral_radius: f64,
    baseline: ScoredGains,
    baseline_spectral_radius: f64,
    /// Wall time of the map itself (all grid episodes and exact tests).
    wall_s: f64,
    /// Wall time of the local refinement of the optimum.
    optimum_wall_s: f64,
}

#[derive(Serialize)]
struct Row {
    kp: f32,
    ti: f32,
    td: f32,
    mse: f32,
    max_y: f32,
    heuristic_unstable: bool,
    exact_unstable: bool,
}

pub fn run(args: &Args) -> Result<(), String> {
    if !(args.step.is_finite() && args.step >= 0.05 && args.step <= 5.0) {
        return Err(format!("--step {} must lie in [0.05, 5]", args.step));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/map-case{}", args.case.number())));
    create_dir(&out)?;
    let sim =
        Simulator::new(paper_setup(args.case, args.plant_gain)?).map_err(|e| e.to_string())?;

    let started = Instant::now();
    let map = StabilityMap::compute(&sim, args.case, args.step);
    let wall_s = started.elapsed().as_secs_f64();
    let summary = map.summary().ok_or("the grid is empty")?;
    let started = Instant::now();
    let optimum = refine_optimum(&sim, args.case, summary.grid_best.gains);
    let optimum_wall_s = started.elapsed().as_secs_f64();

    let closed_loop = ClosedLoop::new(sim.discrete_model());
    let baseline = match args.case {
        Case::One => args
            .case
            .gains(4.56, 8.85, 0.0)
            .map_err(|e| e.to_string())?,
        Case::Two => paper_baseline(),
    };
    let mut probe = sim.clone();
    let report = Summary {
        case: args.case.number(),
        step: args.step,
        points: map.points.len(),
        heuristic_unstable_fraction: summary.heuristic_unstable_fraction,
        exact_unstable_fraction: summary.exact_unstable_fraction,
        grid_best: ScoredGains::new(summary.grid_best.gains, summary.grid_best.mse),
        optimum: ScoredGains::new(optimum.gains, optimum.mse),
        optimum_spectral_radius: closed_loop.spectral_radius(optimum.gains),
        baseline: ScoredGains::new(baseline, probe.unsupervised_outcome(baseline).mse()),
        baseline_spectral_radius: closed_loop.spectral_radius(baseline),
        wall_s,
        optimum_wall_s,
    };

    let mut csv =
        csv::Writer::from_path(out.join("map.csv")).map_err(|e| format!("map.csv: {e}"))?;
    for p in &map.points {
        csv.serialize(Row {
            kp: p.gains.kp(),
            ti: p.gains.ti(),
            td: p.gains.td(),
            mse: p.mse,
            max_y: p.max_y,
            heuristic_unstable: p.heuristic_unstable,
            exact_unstable: p.exact_unstable,
        })
        .map_err(|e| format!("map.csv: {e}"))?;
    }
    csv.flush().map_err(|e| format!("map.csv: {e}"))?;

    let figure = MapFigure {
        title: format!(
            "Stability map, case {} (grid {}): unstable {:.1} % by the paper's rule, {:.1} % by ρ ≥ 1",
            args.case.number(),
            args.step,
            100.0 * summary.heuristic_unstable_fraction,
            100.0 * summary.exact_unstable_fraction
        ),
        case: args.case,
        step: args.step,
        points: &map.points,
        markers: vec![
            (
                format!(
                    "baseline [4.56, 8.85, {:.2}] (ρ = {:.3})",
                    baseline.td(),
                    report.baseline_spectral_radius
                ),
                baseline,
                RGBColor(31, 119, 180),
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
                RGBColor(44, 160, 44),
            ),
        ],
        clouds: Vec::new(),
    };
    map_figure(&out.join("map.png"), &figure)?;
    let text = json::to_string(&report)?;
    write(&out.join("map.json"), &text)?;
    if args.json {
        println!("{text}");
    } else {
        println!(
            "case {}: {} points in {:.3} s; unstable {:.1} % (paper's rule), {:.1} % (spectral radius)",
            report.case,
            report.points,
            wall_s,
            100.0 * report.heuristic_unstable_fraction,
            100.0 * report.exact_unstable_fraction
        );
        let g = report.grid_best;
        println!(
            "grid best  Kp {:.3} τI {:.3} τD {:.3}  MSE {:.4}",
            g.kp, g.ti, g.td, g.mse
        );
        let o = report.optimum;
        println!(
            "optimum    Kp {:.3} τI {:.3} τD {:.3}  MSE {:.4}  (ρ {:.4})",
            o.kp, o.ti, o.td, o.mse, report.optimum_spectral_radius
        );
        println!(
            "baseline   ρ {:.4}, MSE {:.4}",
            report.baseline_spectral_radius, report.baseline.mse
        );
        println!("wrote {}/map.csv, map.png, map.json", out.display());
    }
    Ok(())
}
