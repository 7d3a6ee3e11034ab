//! `pidtune compare`: tuners side by side on one loop, over the same seeds.

use super::LoopArgs;
use super::tune::{parse_seeds, progress_bar};
use crate::app::RunDir;
use crate::app::compare::{Comparison, compare};
use crate::config::{PRESETS, TrainConfig};
use crate::error::{Error, Result};
use crate::report;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub(super) struct Args {
    #[command(flatten)]
    lp: LoopArgs,
    /// The presets to compare, comma-separated: safe-bo, default (DDPG warm-started on the identified model), model-free (DDPG from scratch), paper (DDPG).
    /// The loop file gives the loop (and [safe_bo]); each preset its other training keys.
    #[arg(long, value_delimiter = ',', default_value = "safe-bo,default")]
    tuners: Vec<String>,
    /// Seeds A..B (both included).
    #[arg(long, value_parser = parse_seeds, default_value = "1..10")]
    seeds: (u64, u64),
    /// Episodes of every run (default: each preset's, 50 for safe-bo and 2000 for DDPG).
    #[arg(long)]
    episodes: Option<usize>,
    /// Output directory (default: a new runs/<unix time>-<seed>-<n>); one run's: refused
    /// while another run writes there or when it holds an earlier run's files.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Empty --out first when it holds an earlier run's files.
    #[arg(long)]
    replace: bool,
    /// Print compare.json on stdout instead of the table.
    #[arg(long)]
    json: bool,
}

/// The config of each preset on the file's loop.
fn configs(args: &Args) -> Result<Vec<TrainConfig>> {
    let file = args.lp.config("default", sim::Case::Two)?;
    args.tuners
        .iter()
        .map(|preset| {
            if !PRESETS.contains(&preset.as_str()) {
                return Err(Error::invalid(format!(
                    "--tuners: unknown preset '{preset}': use any of {}",
                    PRESETS.join(", ")
                )));
            }
            let mut config = TrainConfig::preset(preset, file.case)?;
            config.plant = file.plant.clone();
            config.plant_set = file.plant_set.clone();
            config.control = file.control.clone();
            config.baseline = file.baseline;
            config.ranges = file.ranges;
            config.supervisor = file.supervisor.clone();
            config.tuning = file.tuning.clone();
            config.safe_bo = file.safe_bo;
            if let Some(n) = args.episodes {
                config.episodes = n;
            }
            config.validate()?;
            Ok(config)
        })
        .collect()
}

pub(super) fn run(args: &Args) -> Result<()> {
    if let Some(twice) = args
        .tuners
        .iter()
        .enumerate()
        .find(|(k, t)| args.tuners[..*k].contains(t))
        .map(|(_, t)| t)
    {
        return Err(Error::invalid(format!(
            "--tuners names {twice} twice: each preset runs once, into its own folder"
        )));
    }
    let configs = configs(args)?;
    let first = configs
        .first()
        .ok_or_else(|| Error::invalid("--tuners names no preset"))?;
    let definition = args.lp.resolve(first)?;
    crate::app::tune::check_trainable(&definition)?;
    let (a, b) = args.seeds;
    for config in &configs {
        crate::app::tune::check_work(config, &definition, b.saturating_sub(a) + 1)?;
    }
    let seeds: Vec<u64> = (a..=b).collect();
    let run_dir = RunDir::claim_or_new(args.out.as_deref(), a, args.replace)?;
    let out = run_dir.path().to_path_buf();
    let progress = progress_bar((seeds.len() * configs.len()) as u64, "runs");
    let comparison = compare(&configs, &definition, &seeds, &out, || progress.inc(1))?;
    progress.finish_and_clear();
    if args.json {
        out!("{}", report::to_string(&comparison)?);
    } else {
        print_table(&comparison, &out)?;
    }
    Ok(())
}

fn print_table(c: &Comparison, out: &Path) -> Result<()> {
    out!(
        "{}, case {}: optimum MSE {:.4}",
        c.description,
        c.case,
        c.optimum_mse
    );
    out!(
        "{:<8} {:>8}  {:>22}  {:>6}  {:>20}  {:>12}  {:>8}  {:>7}  {:>10}",
        "preset",
        "episodes",
        "episodes to 2 % median [max]",
        "never",
        "final gap median [max]",
        "within 1/2/3 %",
        "switches",
        "ρ ≥ 1",
        "tuner ms"
    );
    for t in &c.tuners {
        out!(
            "{:<8} {:>8}  {:>22}  {:>6}  {:>20}  {:>12}  {:>8}  {:>7}  {:>10.2}",
            t.preset,
            t.episodes,
            format!(
                "{:.0} [{:.0}]",
                t.episodes_to_2pct.median, t.episodes_to_2pct.max
            ),
            t.never_within_2pct,
            format!(
                "{:.2} % [{:.2}]",
                t.gap_to_optimum_pct.median, t.gap_to_optimum_pct.max
            ),
            format!(
                "{}/{}/{} of {}",
                t.within_pct[0],
                t.within_pct[1],
                t.within_pct[2],
                c.seeds.len()
            ),
            format!("{:.0}", t.switches.median),
            t.implemented_unstable_exact_total,
            t.tuner_ms_last_10.median,
        );
    }
    out!(
        "wrote {}: compare.json compare.csv tuners.png and every run's folder",
        out.display()
    );
    Ok(())
}
