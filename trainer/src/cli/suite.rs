//! `pidtune suite`: the benchmark batch of PID processes.

use crate::app::suite::suite;
use crate::error::{Error, Result};
use crate::report;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub(super) struct Args {
    /// The tuner: ddpg (its `default` preset) or safe-bo.
    #[arg(long, default_value = "ddpg", value_parser = ["ddpg", "safe-bo"])]
    tuner: String,
    /// Training episodes per run (default: the tuner's preset's, 2000 or 50).
    #[arg(long)]
    episodes: Option<usize>,
    /// Seed of every run.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Directory of suite.json and responses.png.
    #[arg(long, default_value = "runs/suite")]
    out: PathBuf,
    /// The Markdown report (default: SUITE.md in --out; the repository's is docs/results/SUITE.md).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Tune every process for its setpoint step and a load step of this [objective] load
    /// weight (docs/LOOP.md; default: the step alone).
    #[arg(long)]
    load: Option<f64>,
    /// Only these processes of the batch (comma-separated names; default: all).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Print suite.json on stdout.
    #[arg(long)]
    json: bool,
}

pub(super) fn run(args: &Args) -> Result<()> {
    let preset = if args.tuner == "safe-bo" {
        "safe-bo"
    } else {
        "default"
    };
    let mut config = crate::TrainConfig::preset(preset, sim::Case::Two)?;
    if let Some(n) = args.episodes {
        if !(1..=100_000).contains(&n) {
            return Err(Error::invalid("--episodes must lie in 1..=100000"));
        }
        config.episodes = n;
    }
    // The preset's own bounds too: safe-bo's cap.
    config.validate()?;
    let batch = crate::app::suite::batch();
    if let Some(unknown) = args
        .only
        .iter()
        .find(|n| !batch.iter().any(|p| p.name == n.as_str()))
    {
        let names: Vec<&str> = batch.iter().map(|p| p.name).collect();
        return Err(Error::invalid(format!(
            "--only: no process '{unknown}' in the batch: {}",
            names.join(", ")
        )));
    }
    let chosen: Vec<_> = batch
        .into_iter()
        .filter(|p| args.only.is_empty() || args.only.iter().any(|n| n == p.name))
        .collect();
    let progress = super::tune::progress_bar(chosen.len() as u64, "processes");
    let report_path = args
        .report
        .clone()
        .unwrap_or_else(|| args.out.join("SUITE.md"));
    let runs = crate::app::suite::SuiteRuns {
        preset,
        episodes: config.episodes,
        seed: args.seed,
        load: args.load,
    };
    // Checked before the batch runs; the default, in --out, once that
    // exists (the lock creates it).
    if args.report.is_some() {
        crate::fs::check_outputs(&[("--report", report_path.as_path())], &[])?;
    }
    let _held = crate::app::RunDir::lock(&args.out)?;
    let (json_path, png_path) = (args.out.join("suite.json"), args.out.join("responses.png"));
    crate::fs::check_outputs(
        &[
            ("--out", json_path.as_path()),
            ("--out", png_path.as_path()),
            ("--report", report_path.as_path()),
        ],
        &[],
    )?;
    let report = suite(&chosen, runs, &args.out, &report_path, |_| progress.inc(1))?;
    progress.finish_and_clear();
    if args.json {
        out!("{}", report::to_string(&report)?);
        return Ok(());
    }
    out!(
        "{} processes, {} episodes each, in {:.1} s: {}",
        report.processes.len(),
        report.episodes,
        report.wall_s,
        report.headline()
    );
    for p in &report.processes {
        out!(
            "{:<18} gap {:>6.2} % (Ms ≤ 2), {:>6.2} % (free); final Ms {:.2}",
            p.name,
            p.constrained.gap_to_optimum_pct,
            p.unconstrained.gap_to_optimum_pct,
            p.constrained
                .final_
                .robustness
                .map_or(f64::NAN, |m| m.margins.max_sensitivity)
        );
    }
    out!(
        "wrote {}/suite.json, {}/responses.png, {}",
        args.out.display(),
        args.out.display(),
        report_path.display()
    );
    Ok(())
}
