//! The `pidtune` command line: one module per subcommand.

pub mod map;
pub mod reproduce;
pub mod rules;
pub mod simulate;
pub mod table_commands;
pub mod tune;

use clap::{Parser, Subcommand};
use sim::{Case, LoopSetup, PlantModel};
use std::path::Path;
use std::process::ExitCode;

/// The paper's loop for `case`, with the plant gain `K` replaced.
pub fn paper_setup(case: Case, plant_gain: f64) -> Result<LoopSetup, String> {
    let model =
        PlantModel::sopdt(plant_gain, 25.0, 10.0, 10.0).map_err(|e| format!("plant: {e}"))?;
    Ok(LoopSetup {
        model,
        ..LoopSetup::paper(case)
    })
}

/// `1` or `2` from the command line.
pub fn parse_case(s: &str) -> Result<Case, String> {
    s.parse::<u8>()
        .ok()
        .and_then(Case::from_number)
        .ok_or_else(|| format!("'{s}' is not a case: use 1 or 2"))
}

/// Creates `dir` and its parents.
pub fn create_dir(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))
}

/// Writes `contents` to `path`.
pub fn write(path: &Path, contents: &str) -> Result<(), String> {
    std::fs::write(path, contents).map_err(|e| format!("cannot write {}: {e}", path.display()))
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
    /// Classical tuning rules (IMC-PID, IMC-MAC, closed-loop specified,
    /// Ziegler–Nichols, SIMC) with each one's episode MSE.
    Rules(rules::Args),
    /// Stability map over the paper's grid: both criteria, the best grid
    /// point and the refined optimum.
    Map(map::Args),
    /// Train the stability-preserving DDPG tuner and write its gain table.
    Tune(tune::Args),
    /// Print a gain table as Rust or C source, or JSON.
    Export(table_commands::ExportArgs),
    /// Print a gain table's contents, or the precise reason it is refused.
    Inspect(table_commands::InspectArgs),
    /// Run every experiment of the paper's Section 4 and write
    /// docs/REPRODUCTION.md with the figures and data behind it.
    Reproduce(reproduce::Args),
}

/// Parses the command line and runs the subcommand; exit code 2 for any
/// error, with one line on stderr.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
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
        Command::Rules(args) => rules::run(&args),
        Command::Map(args) => map::run(&args),
        Command::Tune(args) => tune::run(&args),
        Command::Export(args) => table_commands::export(&args),
        Command::Inspect(args) => table_commands::inspect(&args),
        Command::Reproduce(args) => reproduce::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}
