//! `pidtune reproduce`: the paper's Section 4, end to end.

use crate::error::{Error, Result};
use crate::experiments::{Settings, reproduce};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub(super) struct Args {
    /// Directory of the figures and data [default: docs/results].
    #[arg(long)]
    out: Option<PathBuf>,
    /// The Markdown report [default: REPRODUCTION.md in --out, docs/results without it].
    #[arg(long)]
    report: Option<PathBuf>,
    /// Number of seeds (1..=N).
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Training episodes per run (the paper: 2000).
    #[arg(long, default_value_t = 2000)]
    episodes: usize,
}

/// Most `--episodes` a reproduction runs.
const MAX_EPISODES: usize = 100_000;

pub(super) fn run(args: &Args) -> Result<()> {
    if args.seeds == 0 || args.seeds > 100 {
        return Err(Error::invalid("--seeds must lie in 1..=100"));
    }
    // 50× the paper's 2000: 10 seeds of four experiments stay minutes.
    if !(8..=MAX_EPISODES).contains(&args.episodes) {
        return Err(Error::invalid(format!(
            "--episodes must lie in 8..={MAX_EPISODES} (50× the paper's 2000)"
        )));
    }
    // The report lives with the results it reads (docs/results holds the
    // repository's), so a run elsewhere never rewrites the repository's.
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("docs/results"));
    let report = args
        .report
        .clone()
        .unwrap_or_else(|| out.join("REPRODUCTION.md"));
    let settings = Settings {
        out: out.clone(),
        report: report.clone(),
        seeds: args.seeds,
        episodes: args.episodes,
    };
    // Checked before the experiments run; one in --out once that exists
    // (the lock creates it).
    if report.parent() != Some(out.as_path()) {
        crate::fs::check_outputs(&[("--report", report.as_path())], &[])?;
    }
    let _held = crate::app::RunDir::lock(&out)?;
    // Every file it will write, where its folder exists: none may hold a
    // file pidtune did not write. (A folder still to be made holds none.)
    let outputs = crate::experiments::outputs(&settings);
    let present: Vec<(&str, &std::path::Path)> = outputs
        .iter()
        .filter(|path| path.parent().is_some_and(std::path::Path::is_dir))
        .map(|path| {
            let flag = if *path == report { "--report" } else { "--out" };
            (flag, path.as_path())
        })
        .collect();
    crate::fs::check_outputs(&present, &[])?;
    let started = Instant::now();
    reproduce(&settings, |step| {
        eprintln!("[{:6.1} s] {step}", started.elapsed().as_secs_f64())
    })?;
    eprintln!(
        "[{:6.1} s] wrote {} and {}",
        started.elapsed().as_secs_f64(),
        report.display(),
        out.display()
    );
    Ok(())
}
