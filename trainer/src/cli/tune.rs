//! `pidtune tune`: train the stability-preserving DDPG tuner.

use super::LoopArgs;
use crate::app::launch::{self, Outcome};
use crate::app::tune::{Distribution, RunArgs, Summary};
use crate::config::{PRESETS, TrainConfig};
use crate::error::{Error, Result};
use crate::report;
use crate::session::Pretraining;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use loop_file::LoopDefinition;
use runners::link::RunnerSpec;
use sim::Case;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, PoisonError};

#[derive(clap::Args, Debug)]
pub(super) struct Args {
    #[command(flatten)]
    lp: LoopArgs,
    /// The tuner: ddpg (the paper's agent; --preset picks its hyperparameters) or safe-bo
    /// (safe Bayesian optimisation, tens of episodes; the safe-bo preset).
    #[arg(long, value_parser = ["ddpg", "safe-bo"])]
    tuner: Option<String>,
    /// Preset: default (DDPG, the project's, warm-started on a model identified from the baseline episode), model-free (the same DDPG from scratch, as `reproduce` runs it), paper (DDPG, Table 2) or safe-bo.
    #[arg(long)]
    preset: Option<String>,
    /// Training episodes.
    #[arg(long)]
    episodes: Option<usize>,
    /// Seed of the run.
    #[arg(long, conflicts_with = "seeds")]
    seed: Option<u64>,
    /// Several seeds A..B (both included), in parallel, with their distribution.
    #[arg(long, value_parser = parse_seeds)]
    seeds: Option<(u64, u64)>,
    /// Run without the supervisor (the paper's green curves).
    #[arg(long)]
    no_supervisor: bool,
    /// Check every proposal on the loop's model before it runs and refuse those whose
    /// spectral radius is not below 1 − margin ([tuning] shield; on by default for loops
    /// with [plant], off for the paper's loop).
    #[arg(long, conflicts_with = "no_shield")]
    shield: bool,
    /// Run without the shield.
    #[arg(long)]
    no_shield: bool,
    /// The largest maximum sensitivity Ms every proposal must keep ([tuning] max_ms; `inf`:
    /// none): a point of `pidtune tradeoff`'s sweep.
    #[arg(long, value_name = "MS")]
    max_ms: Option<f64>,
    /// Output directory (default: a new runs/<unix time>-<seed>-<n>); one run's: refused
    /// while another run writes there or when it holds an earlier run's files.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Empty --out first when it holds an earlier run's files.
    #[arg(long)]
    replace: bool,
    /// Write the gain table even when the final gains are unstable on the model or were
    /// switched in their own episode.
    #[arg(long)]
    force: bool,
    /// Print summary.json on stdout instead of the human summary.
    #[arg(long)]
    json: bool,
    /// Where the episodes run: sim (the default), tcp:HOST:PORT, serial:PATH[@BAUD],
    /// qemu[:IMAGE] (the Cortex-M4 episode server under QEMU; docs/WIRE.md), or plant:FILE
    /// (the simulator on FILE's [plant], a process the loop's model is not).
    #[arg(long = "loop", value_name = "LOOP", value_parser = parse_loop, conflicts_with = "seeds")]
    loop_spec: Option<RunnerSpec>,
    /// Seconds of silence before a request to the device is sent again (beyond the episode's
    /// own duration on a device that paces its samples).
    #[arg(long, default_value_t = 2.0, value_name = "SECONDS")]
    link_timeout: f64,
    /// Sends of one request before the run stops (and can be resumed).
    #[arg(long, default_value_t = 20, value_name = "N")]
    link_attempts: u32,
    /// Continue the interrupted run in DIR from its checkpoint: every setting is the run's own
    /// (its run.json); the result is the uninterrupted run's.
    #[arg(long, value_name = "DIR", conflicts_with_all = [
        "config", "case", "plant_gain", "rule", "tuner", "preset", "episodes", "seed", "seeds",
        "no_supervisor", "shield", "no_shield", "max_ms", "out", "replace", "force", "loop_spec",
    ])]
    resume: Option<PathBuf>,
    /// With --resume: when the journal holds a damaged record, cut it there and run the
    /// episodes from it on again (on a device: real episodes) instead of refusing.
    #[arg(long, requires = "resume")]
    cut_damaged: bool,
}

fn parse_loop(s: &str) -> std::result::Result<RunnerSpec, String> {
    RunnerSpec::parse(s).map_err(|e| e.to_string())
}

fn report(summary: &Summary, definition: &LoopDefinition, out: &Path, as_json: bool) -> Result<()> {
    if as_json {
        out!("{}", report::to_string(summary)?);
    } else {
        out!("{}", definition.describe());
        if let Some(objective) = definition.objective {
            out!("{}", objective.describe());
        }
        if let Some(effort) = definition.effort {
            out!("{}", effort.describe());
        }
        print_summary(summary, out)?;
    }
    Ok(())
}

pub(super) fn parse_seeds(s: &str) -> std::result::Result<(u64, u64), String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("'{s}' is not a range A..B"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u64>()
            .map_err(|_| format!("'{v}' in '{s}' is not a seed"))
    };
    let (a, b) = (parse(a)?, parse(b)?);
    if a > b || b - a >= 1000 {
        return Err(format!(
            "'{s}' must be A..B with A ≤ B and at most 1000 seeds"
        ));
    }
    Ok((a, b))
}

/// The run's configuration: preset or file, then the command-line flags.
fn config(args: &Args) -> Result<TrainConfig> {
    // --tuner safe-bo picks its preset; a preset or file that names the
    // other tuner is refused below.
    let preset = match (args.preset.as_deref(), args.tuner.as_deref()) {
        (Some(p), _) => p,
        (None, Some("safe-bo")) => "safe-bo",
        (None, _) => "default",
    };
    if !PRESETS.contains(&preset) {
        return Err(Error::invalid(format!(
            "unknown preset '{preset}': use one of {}",
            PRESETS.join(", ")
        )));
    }
    let mut config = args.lp.config(preset, Case::Two)?;
    if args.preset.is_some() && args.lp.config.is_some() && config.preset != preset {
        return Err(Error::invalid(format!(
            "--preset {preset} disagrees with the config's preset '{}'",
            config.preset
        )));
    }
    if let Some(tuner) = args.tuner.as_deref()
        && config.tuner.name() != tuner
    {
        return Err(Error::invalid(format!(
            "--tuner {tuner} disagrees with preset '{}', whose tuner is {}",
            config.preset,
            config.tuner.name()
        )));
    }
    if let Some(n) = args.episodes {
        config.episodes = n;
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if args.no_supervisor {
        config.supervisor.enabled = Some(false);
    }
    if args.shield || args.no_shield {
        config.tuning.shield = Some(args.shield);
    }
    if let Some(ms) = args.max_ms {
        config.tuning.max_ms = Some(ms);
    }
    config.validate()?;
    Ok(config)
}

pub(super) fn run(args: &Args) -> Result<()> {
    let bar = Bar(Mutex::new(ProgressBar::hidden()));
    let finished = match &args.resume {
        Some(dir) => launch::resume(dir, args.cut_damaged, &bar)?,
        None => {
            let config = config(args)?;
            let definition = args.lp.resolve(&config)?;
            let spec = args.loop_spec.clone().unwrap_or(RunnerSpec::Simulated);
            let run_args = RunArgs {
                config,
                plant_gain: args.lp.plant_gain,
                loop_spec: spec.to_string(),
                link_timeout_s: args.link_timeout,
                link_attempts: args.link_attempts,
                force: args.force,
                seeds: args.seeds.map(|(a, b)| [a, b]),
            };
            launch::start(
                run_args,
                definition,
                args.out.as_deref(),
                args.replace,
                &bar,
            )?
        }
    };
    match &finished.outcome {
        Outcome::One(summary) => report(summary, &finished.definition, &finished.out, args.json),
        Outcome::Seeds(d) => report_seeds(d, &finished.args.config, &finished.out, args.json),
    }
}

/// A multi-seed run's printed distribution.
fn report_seeds(d: &Distribution, config: &TrainConfig, out: &Path, as_json: bool) -> Result<()> {
    if as_json {
        out!("{}", report::to_string(d)?);
        return Ok(());
    }
    out!(
        "{} seeds, case {}, preset {}: final MSE median {:.4} [{:.4}, {:.4}], gap to optimum median {:.2} % [{:.2}, {:.2}], within 2 %: {}/{}",
        d.seeds.len(),
        config.case.number(),
        config.preset,
        d.final_mse.median,
        d.final_mse.min,
        d.final_mse.max,
        d.gap_to_optimum_pct.median,
        d.gap_to_optimum_pct.min,
        d.gap_to_optimum_pct.max,
        d.within_2pct_of_optimum,
        d.seeds.len()
    );
    out!(
        "switches median {:.0} [{:.0}, {:.0}]; implemented unstable: {} by the paper's rule, {} by ρ ≥ 1; wrote {}/summary.json",
        d.switches.median,
        d.switches.min,
        d.switches.max,
        d.implemented_unstable_heuristic_total,
        d.implemented_unstable_exact_total,
        out.display()
    );
    let refused = d.not_exported();
    if refused > 0 {
        out!(
            "NOT EXPORTED for {refused} of {} seeds (see not_exported in their summary.json); --force writes them anyway",
            d.runs.len()
        );
    }
    Ok(())
}

/// The run's progress as a bar on stderr: a new bar for each stage.
struct Bar(Mutex<ProgressBar>);

impl Bar {
    fn get(&self) -> MutexGuard<'_, ProgressBar> {
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl launch::Progress for Bar {
    fn begin(&self, len: u64, unit: &str) {
        *self.get() = progress_bar(len, unit);
    }
    fn tick(&self) {
        self.get().inc(1);
    }
    fn end(&self) {
        self.get().finish_and_clear();
    }
}

/// A progress bar on stderr, hidden when stderr is not a terminal.
pub(super) fn progress_bar(len: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::stderr());
        let style = ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {unit} ({{eta}} left)"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar());
        bar.set_style(style);
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar
}

fn print_summary(s: &Summary, out: &Path) -> Result<()> {
    out!(
        "case {}, preset {}, seed {}, {} episodes in {:.3} s ({})",
        s.case,
        s.preset,
        s.seed,
        s.episodes,
        s.wall_s,
        if s.supervised {
            "supervised"
        } else {
            "no supervisor"
        }
    );
    match &s.pretraining {
        Some(Pretraining::Ran {
            model,
            systematic_nrmse,
            episodes,
            wall_s,
            ..
        }) => out!(
            "warm start: {episodes} episodes in {wall_s:.2} s on the model identified from the baseline episode, {model} (systematic NRMSE {systematic_nrmse:.4})"
        ),
        Some(Pretraining::Skipped { reason }) => out!("no warm start: {reason}"),
        None => {}
    }
    let basis = &s.basis;
    if basis.same_plant {
        out!(
            "measured on the plant = predicted on the model: {} (summary.json basis)",
            basis.plant
        );
    } else {
        out!(
            "measured: the episodes on {}; predicted: on {} (summary.json basis)",
            basis.plant,
            basis.model
        );
    }
    out!(
        "measured: {} switches, {} proposals refused (their projection ran), lowest reward (−MSE) {:.2}, baseline episode MSE {}",
        s.switches,
        s.refused,
        s.min_reward,
        s.baseline_mse_measured
            .map_or("—".to_string(), |m| format!("{m:.4}"))
    );
    out!(
        "predicted: final gains Kp {:.4} τI {:.4} τD {:.4}: MSE {:.4} (ρ {:.4}), {:.2} % from the optimum MSE {:.4} (Kp {:.4} τI {:.4} τD {:.4})",
        s.final_.gains.kp(),
        s.final_.gains.ti(),
        s.final_.gains.td(),
        s.final_.mse,
        s.final_spectral_radius,
        s.gap_to_optimum_pct,
        s.optimum.mse,
        s.optimum.gains.kp(),
        s.optimum.gains.ti(),
        s.optimum.gains.td()
    );
    let robustness =
        |s: &crate::report::ScoredGains| s.robustness.map_or(String::new(), |m| m.describe());
    out!(
        "predicted: robustness: final {}; optimum {}",
        robustness(&s.final_),
        robustness(&s.optimum)
    );
    let all_day = |g: &crate::report::ScoredGains| match (g.load_iae, g.noise_gain) {
        (Some(load), Some(noise)) => format!("load-step IAE {load:.3}, noise gain {noise:.3}"),
        _ => "unstable: none".into(),
    };
    out!(
        "predicted: all day (a 10 % load step, white noise on y): final {}; optimum {}",
        all_day(&s.final_),
        all_day(&s.optimum)
    );
    if let Some(robust) = &s.robust {
        out!("predicted: final gains {}", robust.describe());
    }
    for c in s.active_constraints.iter().flatten() {
        out!(
            "predicted: the final gains sit on {} = {} ({}): with it widened 2× the optimum costs {} against {:.4}; change {} to move it",
            c.name,
            c.bound,
            if c.key.starts_with("ranges") {
                "a [ranges] bound"
            } else {
                "an active robustness bound"
            },
            c.widened_optimum_mse
                .map_or("—".into(), |m| format!("MSE {m:.4}")),
            s.optimum.mse,
            c.key
        );
    }
    out!(
        "predicted: baseline ({}) MSE {:.4}, R_bmk {:.4}; implemented gains unstable: {} by the paper's rule, {} by ρ ≥ 1",
        s.control.baseline_origin,
        s.baseline_mse,
        s.r_bmk,
        s.implemented_unstable_heuristic,
        s.implemented_unstable_exact,
    );
    match s.max_spectral_radius {
        Some(bound) if bound < 1.0 => out!(
            "shield: {} proposals refused before they ran, each checked on the model for ρ < {bound:.5}{}",
            s.refused,
            s.max_ms
                .map_or(String::new(), |ms| format!(" and Ms ≤ {ms}"))
        ),
        _ => {}
    }
    if let Some(why) = &s.forced {
        out!("FORCED: the table was written by --force although {why}");
    }
    if let Some(form) = &s.controller_form {
        out!("predicted: {}", form.chose);
    }
    if let Some(table) = s.table.as_ref().filter(|_| s.control.objective.is_some()) {
        out!("{}", table.chose);
    }
    match &s.not_exported {
        None => out!(
            "wrote {}: episodes.csv summary.json gains.bin gains.rs gains.h and figures",
            out.display()
        ),
        Some(why) => out!(
            "NOT EXPORTED: {why}; no gains.bin written (--force writes it anyway). Wrote {}: episodes.csv summary.json and figures",
            out.display()
        ),
    }
    Ok(())
}
