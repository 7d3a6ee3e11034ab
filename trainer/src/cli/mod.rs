//! The `pidtune` command line: one module per subcommand, each parsing its
//! flags into a loop and a request for [`crate::app`], and printing what
//! comes back.

/// `println!` that returns an error instead of panicking when stdout is
/// closed or full (`pidtune export > gains.h` on a full disk, `| head`).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
            .map_err(|e| $crate::error::Error::io("<stdout>", e))?;
    }};
}

mod commission;
mod compare;
mod identify;
mod map;
mod relay;
mod reproduce;
mod simulate;
mod suite;
mod table;
mod tradeoff;
mod tune;
mod tuning_rules;

use crate::config::TrainConfig;
use crate::error::{Error, Result};
use clap::{Parser, Subcommand};
use loop_file::LoopDefinition;
use sim::Case;
use std::path::PathBuf;
use std::process::ExitCode;

/// The flags that pick the loop, shared by every loop command.
#[derive(clap::Args, Debug, Clone)]
struct LoopArgs {
    /// Loop file: [plant], [loop], [baseline], [ranges], [supervisor] (docs/LOOP.md),
    /// and for `tune` any training key (docs/TRAINING.md). Without it: the paper's loop.
    #[arg(long)]
    config: Option<PathBuf>,
    /// 1: (Kp, τI) with τD = 2τI/3; 2: (Kp, τI, τD). In the paper's loop it also picks the
    /// output limits: [0, 100] and [−20, 100].
    #[arg(long, value_parser = parse_case)]
    case: Option<Case>,
    /// The plant's low-frequency gain K (G(0), or the velocity gain of an integrating
    /// plant), replacing the file's or the paper's.
    #[arg(long, allow_hyphen_values = true)]
    plant_gain: Option<f64>,
    /// The supervisor's switch rule: paper (the default), trajectory, divergence or
    /// combined ([supervisor] rule; docs/SEMANTICS.md §5).
    #[arg(long, value_parser = ["paper", "trajectory", "divergence", "combined"])]
    rule: Option<String>,
}

impl LoopArgs {
    /// The config of `preset` (or the file's), for the flag's case or
    /// `default_case`.
    fn config(&self, preset: &str, default_case: Case) -> Result<TrainConfig> {
        let case = self.case.unwrap_or(default_case);
        let mut config = match &self.config {
            Some(path) => TrainConfig::from_file(path, preset, case)?,
            None => TrainConfig::preset(preset, case)?,
        };
        if let Some(case) = self.case {
            config.case = case;
        }
        if let Some(rule) = &self.rule {
            config.supervisor.rule = Some(rule.clone());
        }
        Ok(config)
    }

    /// The files these flags read, as `check_outputs` takes them: no
    /// output may be one of them.
    fn inputs(&self) -> Vec<(&'static str, &std::path::Path)> {
        self.config
            .iter()
            .map(|c| ("--config", c.as_path()))
            .collect()
    }

    /// `config`'s loop with the plant-gain flag applied.
    fn resolve(&self, config: &TrainConfig) -> Result<LoopDefinition> {
        config.loop_definition_at(self.plant_gain)
    }

    /// [`LoopArgs::resolve`] for a command that analyses the loop
    /// (`simulate`, `rules`, `map`): a baseline unstable on the model is
    /// analysed, not refused as `tune` refuses it, but said on stderr in
    /// one line.
    fn resolve_to_analyse(&self, config: &TrainConfig) -> Result<LoopDefinition> {
        let definition = self.resolve(config)?;
        if let Err(e) = crate::app::tune::check_trainable(&definition) {
            eprintln!("warning: {e}; tune refuses this loop");
        }
        Ok(definition)
    }
}

/// `1` or `2` from the command line.
fn parse_case(s: &str) -> std::result::Result<Case, String> {
    s.parse::<u8>()
        .ok()
        .and_then(Case::from_number)
        .ok_or_else(|| format!("'{s}' is not a case: use 1 or 2"))
}

/// `--u-min` / `--u-max` laid over the config's limits (the paper's case
/// limits when the loop is the paper's).
fn override_limits(config: &mut TrainConfig, min: Option<f32>, max: Option<f32>) -> Result<()> {
    if min.is_none() && max.is_none() {
        return Ok(());
    }
    let base = config.control.u_limits.or_else(|| {
        let limits = sim::paper_limits(config.case);
        config
            .plant
            .is_none()
            .then_some([limits.min(), limits.max()])
    });
    let [lo, hi] = match (base, min, max) {
        (_, Some(lo), Some(hi)) => [lo, hi],
        (Some([_, hi]), Some(lo), None) => [lo, hi],
        (Some([lo, _]), None, Some(hi)) => [lo, hi],
        _ => {
            return Err(Error::invalid(
                "give both --u-min and --u-max, or loop.u_limits in the loop file",
            ));
        }
    };
    config.control.u_limits = Some([lo, hi]);
    Ok(())
}

#[derive(Parser, Debug)]
#[command(name = "pidtune", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one closed-loop step test and report its metrics.
    Simulate(simulate::Args),
    /// Tuning rules for the loop's plant (AMIGO, SIMC; for second-order plants also the
    /// paper's IMC-PID, IMC-MAC, closed-loop specified, Ziegler–Nichols, SIMC PID), each with
    /// its episode MSE.
    Rules(tuning_rules::Args),
    /// Stability map over the loop's grid: both criteria, the best grid point and the refined
    /// optimum.
    Map(map::Args),
    /// Tune the loop (DDPG or safe Bayesian optimisation) and write its gain table.
    Tune(tune::Args),
    /// Run several tuners (presets) on the loop over the same seeds: the cost of their
    /// deployable gains against episodes (tuners.png), compare.json and compare.csv.
    Compare(compare::Args),
    /// Print a gain table as Rust or C source, or JSON.
    Export(table::ExportArgs),
    /// Print a gain table's contents, or the precise reason it is refused.
    Inspect(table::InspectArgs),
    /// Tune a batch of standard PID benchmark processes with and without the robustness
    /// constraint, against the baseline, AMIGO and SIMC: suite.json, SUITE.md, a figure.
    Suite(suite::Args),
    /// Fit FOPDT, SOPDT and integrating models to a step-test record (CSV t,u,y) and write
    /// the loop file of the best.
    Identify(identify::Args),
    /// What robustness costs: the constrained optimum for a sweep of Ms bounds, beside SIMC PI
    /// and IMC PID tuned to the same Ms, each with its step cost, load-step IAE, margins,
    /// overshoot and noise gain: tradeoff.json, tradeoff.png.
    Tradeoff(tradeoff::Args),
    /// Commission a device from nothing: a bump test on it, the model set identified from
    /// its record, the derived baseline certified and verified with one episode on the
    /// device, the loop file written.
    Commission(commission::Args),
    /// Run the device's relay experiment (commission-core) on the loop's simulated plant,
    /// with noise, and print Ku and Pu beside the sampled loop's exact values.
    Relay(relay::Args),
    /// Run every experiment of the paper's Section 4 and write
    /// docs/results/REPRODUCTION.md with the figures and data behind it.
    Reproduce(reproduce::Args),
}

/// Parses the command line and runs the subcommand; exit code 2 for any
/// error, with one line on stderr, except a failed device link
/// ([`crate::EXIT_LINK`], with a line naming `tune --resume`).
pub fn main() -> ExitCode {
    // A negative number is a flag's value (`--seed -1` is then refused as
    // the number it is), not an unknown flag.
    let parsed = <Cli as clap::CommandFactory>::command()
        .mut_subcommands(|command| command.allow_negative_numbers(true))
        .try_get_matches()
        .and_then(|matches| <Cli as clap::FromArgMatches>::from_arg_matches(&matches));
    let cli = match parsed {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => {
            // One clear line: clap's first line names the argument and the
            // problem; its usage block would bury it.
            let rendered = e.render().to_string();
            let first = rendered
                .lines()
                .next()
                .unwrap_or("error: invalid arguments");
            eprintln!("{first} (see 'pidtune --help')");
            return ExitCode::from(2);
        }
        Err(e) => {
            // --help and --version
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
    };
    let result = match cli.command {
        Command::Simulate(args) => simulate::run(&args),
        Command::Rules(args) => tuning_rules::run(&args),
        Command::Map(args) => map::run(&args),
        Command::Tune(args) => tune::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Export(args) => table::export(&args),
        Command::Inspect(args) => table::inspect(&args),
        Command::Identify(args) => identify::run(&args),
        Command::Suite(args) => suite::run(&args),
        Command::Relay(args) => relay::run(&args),
        Command::Commission(args) => commission::run(&args),
        Command::Tradeoff(args) => tradeoff::run(&args),
        Command::Reproduce(args) => reproduce::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            let message = error.to_string();
            eprintln!("error: {}", message.lines().next().unwrap_or("failed"));
            if let Some(hint) = error.hint() {
                eprintln!("{hint}");
            }
            ExitCode::from(error.exit_code())
        }
    }
}
