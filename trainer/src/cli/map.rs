//! `pidtune map`: the stability map of a loop, with both criteria.

use super::LoopArgs;
use crate::app::map::map;
use crate::error::{Error, Result};
use crate::report;
use sim::Case;
use sim::stability::GridSpec;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub(super) struct Args {
    #[command(flatten)]
    lp: LoopArgs,
    /// Grid step of every parameter (default: 0.2 in the paper's loop, 1/40 of each range
    /// otherwise).
    #[arg(long)]
    step: Option<f32>,
    /// Directory for map.csv, map.png and map.json (default: runs/map-case<N>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

/// Most grid points a map runs (the paper's Case 2 grid has 195 075).
const MAX_POINTS: usize = 2_000_000;

pub(super) fn run(args: &Args) -> Result<()> {
    // A loop file's default is Case 2 (its three [ranges]); the paper's
    // loop keeps its documented Case 1.
    let default_case = if args.lp.config.is_some() {
        Case::Two
    } else {
        Case::One
    };
    let config = args.lp.config("default", default_case)?;
    let definition = args.lp.resolve_to_analyse(&config)?;
    let grid = match args.step {
        None => None,
        Some(step) => {
            let widest = [
                definition.ranges.kp,
                definition.ranges.ti,
                definition.ranges.td,
            ]
            .iter()
            .map(|r| r.max - r.min)
            .fold(0.0, f32::max);
            if !(step.is_finite() && step > 0.0 && step <= widest) {
                return Err(Error::invalid(format!(
                    "--step {step} must lie in (0, {widest}], the widest range"
                )));
            }
            Some(GridSpec::uniform(definition.ranges, step))
        }
    };
    // Counted before the grid is built: a tiny step must be refused, not
    // allocated (a step of 10⁻⁵ asked for 1.8·10¹³ bytes).
    let points = grid.unwrap_or(definition.grid).count(definition.case);
    if points > MAX_POINTS as u64 {
        return Err(Error::invalid(format!(
            "--step gives {points} grid points, more than the {MAX_POINTS} a map runs"
        )));
    }
    let steps = points as f64 * f64::from(definition.setup.test.samples);
    if steps > crate::app::tune::MAX_SAMPLE_STEPS {
        return Err(Error::invalid(format!(
            "{points} grid points × {} samples = {steps:.1e} steps, more than the {:e} a map runs (minutes): lower loop.samples or coarsen --step",
            definition.setup.test.samples,
            crate::app::tune::MAX_SAMPLE_STEPS
        )));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/map-case{}", definition.case.number())));
    let _held = crate::app::RunDir::lock(&out)?;
    let outputs = ["map.csv", "map.png", "map.json"].map(|name| out.join(name));
    crate::fs::check_outputs(
        &outputs.each_ref().map(|path| ("--out", path.as_path())),
        &args.lp.inputs(),
    )?;
    let report = map(&definition, grid, &out)?;
    if args.json {
        out!("{}", report::to_string(&report)?);
        return Ok(());
    }
    out!(
        "case {}: {} points in {:.3} s; unstable {:.1} % (paper's rule, MSE > {}), {:.1} % (spectral radius)",
        report.case,
        report.points,
        report.wall_s,
        100.0 * report.heuristic_unstable_fraction,
        report.heuristic_threshold,
        100.0 * report.exact_unstable_fraction
    );
    let g = report.grid_best;
    out!(
        "grid best  Kp {:.3} τI {:.3} τD {:.3}  MSE {:.4}",
        g.gains.kp(),
        g.gains.ti(),
        g.gains.td(),
        g.mse
    );
    let robustness =
        |s: &crate::report::ScoredGains| s.robustness.map_or(String::new(), |m| m.describe());
    let o = report.optimum;
    out!(
        "optimum    Kp {:.3} τI {:.3} τD {:.3}  MSE {:.4}  (ρ {:.4}; {})",
        o.gains.kp(),
        o.gains.ti(),
        o.gains.td(),
        o.mse,
        report.optimum_spectral_radius,
        robustness(&o)
    );
    if let Some(r) = &report.optimum_robust {
        out!("           {}", r.describe());
    }
    let b = report.baseline;
    out!(
        "baseline   Kp {:.3} τI {:.3} τD {:.3}  MSE {:.4}  (ρ {:.4}; {})",
        b.gains.kp(),
        b.gains.ti(),
        b.gains.td(),
        b.mse,
        report.baseline_spectral_radius,
        robustness(&b)
    );
    if let Some(r) = &report.baseline_robust {
        out!("           {}", r.describe());
    }
    out!("wrote {}/map.csv, map.png, map.json", out.display());
    Ok(())
}
