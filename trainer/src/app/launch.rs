//! Starting and resuming a `tune` run — the CLI parses the flags and prints
//! the outcome; this decides: the checks before any work, the run
//! directory claimed and `run.json` written, one seed or several in
//! parallel, a run refused at its start leaving the directory as it found
//! it, and what `--resume` may continue.

use super::RunDir;
use super::tune::{
    Distribution, JOURNAL, RunArgs, RunTarget, STARTED_FILES, Summary, check_trainable, check_work,
    journal_is_empty, run_one, run_seeds,
};
use crate::config::TrainConfig;
use crate::error::{Error, Result};
use loop_file::LoopDefinition;
use runners::link::RunnerSpec;
use std::path::{Path, PathBuf};

/// How a run shows its progress (the CLI: a progress bar on stderr).
pub trait Progress: Sync {
    /// The run has `len` `unit`s to go (`episodes`, `seeds`).
    fn begin(&self, len: u64, unit: &str);
    /// One more is done.
    fn tick(&self);
    /// The run has ended.
    fn end(&self);
}

/// What a run produced.
#[derive(Debug)]
pub enum Outcome {
    /// One seed's summary (its `summary.json`).
    One(Box<Summary>),
    /// Several seeds' distribution (the run directory's `summary.json`).
    Seeds(Distribution),
}

/// A run that has ended: its arguments, its loop, its directory and what
/// it produced.
#[derive(Debug)]
pub struct Finished {
    /// The run's arguments (its `run.json`).
    pub args: RunArgs,
    /// The loop it tuned.
    pub definition: LoopDefinition,
    /// Its run directory.
    pub out: PathBuf,
    /// What it produced.
    pub outcome: Outcome,
}

/// Starts the run of `args` on `definition` (`args.config` resolved) in
/// `out` (a new directory under `runs/` without it; `replace` empties one
/// that holds an earlier run's files), and runs it to its end.
///
/// # Errors
/// Before any work: a loop `tune` cannot train, a `--loop plant:` file
/// without `[plant]`, a loop a device cannot run, bad link settings, a used
/// directory. Then the run's own. A run refused at its start (no episode
/// recorded) leaves the directory as it found it.
pub fn start(
    args: RunArgs,
    definition: LoopDefinition,
    out: Option<&Path>,
    replace: bool,
    progress: &dyn Progress,
) -> Result<Finished> {
    check_trainable(&definition)?;
    check_work(&args.config, &definition, seed_count(&args))?;
    let spec = RunnerSpec::parse(&args.loop_spec)?;
    match &spec {
        RunnerSpec::Plant(file) => {
            TrainConfig::plant_of(file, definition.case)?;
        }
        device if device.is_device() => runners::refuse_simulator_only(&definition)?,
        _ => {}
    }
    let target = RunTarget {
        spec,
        timing: args.timing()?,
        resume: false,
        cut_damaged: false,
    };
    let run_dir = RunDir::claim_or_new(out, args.config.seed, replace)?;
    let out = run_dir.path().to_path_buf();
    args.write(&out)?;
    let outcome = if args.seeds.is_some() {
        Outcome::Seeds(seeds(&args, &definition, &out, false, false, progress)?)
    } else {
        match one(&args, &definition, &out, &target, progress) {
            Ok(summary) => Outcome::One(Box::new(summary)),
            Err(e) => {
                // Refused at its start (a device that cannot be reached, a
                // first episode that failed): no episode to resume, so the
                // directory is left as the run found it.
                if journal_is_empty(&out) {
                    run_dir.abandon(&STARTED_FILES);
                    return Err(e);
                }
                return Err(resumable(e, out));
            }
        }
    };
    Ok(Finished {
        args,
        definition,
        out,
        outcome,
    })
}

/// Continues the interrupted run in `dir` from its checkpoint with the
/// run's own arguments: a single run from its journal, or the unfinished
/// seeds of a multi-seed run. `cut_damaged`: a damaged journal record is
/// cut and its episodes run again instead of refusing.
///
/// # Errors
/// No run directory, a finished run, a missing checkpoint, the run's own.
pub fn resume(dir: &Path, cut_damaged: bool, progress: &dyn Progress) -> Result<Finished> {
    if !dir.is_dir() {
        return Err(Error::invalid(format!(
            "--resume {}: no such run directory",
            dir.display()
        )));
    }
    let run_dir = RunDir::lock(dir)?;
    let args = RunArgs::read(dir)?;
    let finished = dir.join("summary.json").is_file();
    if args.seeds.is_none() && !dir.join(JOURNAL).is_file() || args.seeds.is_some() && finished {
        return Err(Error::invalid(format!(
            "{}: {}",
            dir.display(),
            if finished {
                "the run there has finished"
            } else {
                "its checkpoint (episodes.journal) is missing"
            }
        )));
    }
    args.config.validate()?;
    let definition = args.config.loop_definition_at(args.plant_gain)?;
    check_trainable(&definition)?;
    check_work(&args.config, &definition, seed_count(&args))?;
    let out = run_dir.path().to_path_buf();
    let outcome = if args.seeds.is_some() {
        Outcome::Seeds(seeds(
            &args,
            &definition,
            &out,
            true,
            cut_damaged,
            progress,
        )?)
    } else {
        let target = RunTarget {
            spec: RunnerSpec::parse(&args.loop_spec)?,
            timing: args.timing()?,
            resume: true,
            cut_damaged,
        };
        match one(&args, &definition, &out, &target, progress) {
            Ok(summary) => Outcome::One(Box::new(summary)),
            Err(e) => return Err(resumable(e, out)),
        }
    };
    Ok(Finished {
        args,
        definition,
        out,
        outcome,
    })
}

/// A run that stopped on its device link, with episodes journaled in
/// `dir`, says how to continue it; any other error is what it is.
fn resumable(e: Error, dir: PathBuf) -> Error {
    if e.is_link() {
        Error::Resumable {
            source: Box::new(e),
            dir,
        }
    } else {
        e
    }
}

/// One seed's run, its episodes counted.
fn one(
    args: &RunArgs,
    definition: &LoopDefinition,
    out: &Path,
    target: &RunTarget,
    progress: &dyn Progress,
) -> Result<Summary> {
    let reference = crate::app::tune::reference(definition)?;
    progress.begin(args.config.episodes as u64, "episodes");
    let summary = run_one(
        &args.config,
        definition,
        out,
        &reference,
        args.force,
        target,
        |_| progress.tick(),
    );
    progress.end();
    summary
}

/// The seeds of a multi-seed run, in parallel, each counted when done.
fn seeds(
    args: &RunArgs,
    definition: &LoopDefinition,
    out: &Path,
    resume: bool,
    cut_damaged: bool,
    progress: &dyn Progress,
) -> Result<Distribution> {
    let [first, last] = args.seeds.unwrap_or([0, 0]);
    progress.begin(last - first + 1, "seeds");
    let d = run_seeds(args, definition, out, resume, cut_damaged, || {
        progress.tick();
    });
    progress.end();
    d
}

/// How many seeds `args` runs.
fn seed_count(args: &RunArgs) -> u64 {
    args.seeds.map_or(1, |[a, b]| b.saturating_sub(a) + 1)
}
