//! Training runs: the loop and the tuner built from a config, episodes
//! streamed to `episodes.csv`, then the summary, the gain table (only for
//! gains that are safe to deploy) and the figures.

use super::commission::{Disagreement, agreement};
use super::pretrain;
use crate::app::table;
use crate::config::{TrainConfig, TunerKind};
use crate::error::{Error, Result};
use crate::fs::{atomically, create_dir, write_file};
use crate::plot::palette;
use crate::plot::{
    Curve, GainSeries, MapFigure, Trace, gains_over_episodes, learning_curve, map_figure,
    response_figure,
};
use crate::report::{self, ScoredGains};
use crate::session::{EpisodeRow, Pretraining, Session, Training, train};
use loop_file::LoopDefinition;
use loop_file::Reference;
use pid_core::Gains;
use runners::link::RunnerSpec;
use runners::{
    DeviceRunner, EpisodeRunner, Journal, Journaled, LinkStats, LinkTiming, SimulatedRunner,
};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tuners::{DdpgTuner, SafeBoTuner};

/// `summary.json` of one run.
#[derive(Serialize, Clone, Debug)]
pub struct Summary {
    /// 1 or 2.
    pub case: u8,
    /// The preset.
    pub preset: String,
    /// The seed.
    pub seed: u64,
    /// Training episodes.
    pub episodes: usize,
    /// Whether the supervisor ran.
    pub supervised: bool,
    /// The deployed gains, their unsupervised MSE and their margins.
    #[serde(rename = "final")]
    pub final_: ScoredGains,
    /// Whether the final gains' own supervised episode switched.
    pub final_switched: bool,
    /// Spectral radius of the final gains' sampled closed loop.
    pub final_spectral_radius: f64,
    /// Whether `gains.bin` (and its sources) were written.
    pub exported: bool,
    /// Why not, when not.
    pub not_exported: Option<String>,
    /// The refusal `--force` overrode: the table was written although
    /// this holds (also a comment at the top of `gains.rs` and `gains.h`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub forced: Option<String>,
    /// The supervisor settings `gains.bin` states, when written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub table: Option<TableSupervisor>,
    /// `[controller]`'s tuned parts as chosen for the final gains; every
    /// figure of the summary is then of the loop with that form.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller_form: Option<FormJson>,
    /// The episode of highest reward: the gains it ran.
    pub best: ScoredGains,
    /// The optimum within the ranges under the same settings.
    pub optimum: ScoredGains,
    /// `100 (final / optimum − 1)`.
    pub gap_to_optimum_pct: f64,
    /// Episodes the supervisor switched.
    pub switches: usize,
    /// Proposals refused before they ran (outside `[tuning]`'s robustness
    /// constraint): never run, never adopted; their episodes ran their
    /// projection onto the constraint.
    pub refused: usize,
    /// The robustness constraint's `Ms` bound, if any.
    pub max_ms: Option<f64>,
    /// The shield's bound on the spectral radius (`1`: stability alone),
    /// if any: proposals at or above it were refused.
    pub max_spectral_radius: Option<f64>,
    /// The model identified from the baseline episode that the shield
    /// checked proposals on (`[tuning] shield_model = "identified"`);
    /// `null`: the loop's own.
    pub shield_model: Option<String>,
    /// Episodes whose implemented gains are unstable by the paper's rule.
    pub implemented_unstable_heuristic: usize,
    /// ... by the spectral radius.
    pub implemented_unstable_exact: usize,
    /// Lowest episode reward on the paper's scale, −MSE.
    pub min_reward: f64,
    /// Lowest reward the agent learnt from (the preset's reward scale).
    pub min_agent_reward: f64,
    /// Largest episode MSE.
    pub max_mse: f32,
    /// MSE of the baseline's episode on the loop's model.
    pub baseline_mse: f32,
    /// MSE of the baseline's episode as the plant ran it (the run's first
    /// episode: the simulator's or the device's).
    pub baseline_mse_measured: Option<f32>,
    /// `R_bmk` in force.
    pub r_bmk: f32,
    /// The first episode `k` from which every later deployable gain set's
    /// noise-free, unsupervised cost is within 2 % of the optimum (the same
    /// measure for every tuner); `null` if the last is not.
    pub episodes_to_2pct: Option<usize>,
    /// Plant time the run's episodes took: episodes × samples × `Δt` (s).
    pub plant_time_s: f64,
    /// Wall time of the training loop.
    pub wall_s: f64,
    /// The tuner's computation per episode (ms): over the run, and the
    /// median of its last ten episodes (its cost once it has learnt from
    /// all but those).
    pub tuner_ms: TunerTime,
    /// The tuner's warm start on the identified model, if asked for.
    pub pretraining: Option<Pretraining>,
    /// Where each figure comes from: measured on the plant that ran the
    /// episodes, or predicted on the loop's model.
    pub basis: Basis,
    /// The limits the final gains sit on (predicted): a `[ranges]` bound or
    /// a robustness bound, each with the optimum's cost with it widened 2×.
    /// Absent where not computed (the suite's and the reproduction's runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub active_constraints: Option<Vec<super::active::ActiveConstraint>>,
    /// The final gains over the loop's model set (predicted); absent
    /// without a set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustJson>,
    /// The loop as run.
    #[serde(rename = "loop")]
    pub control: LoopJson,
    /// The config.
    pub config: TrainConfig,
}

/// Where the figures of a [`Summary`] come from (docs/OUTPUTS.md).
#[derive(Serialize, Clone, Debug)]
pub struct Basis {
    /// The plant that ran the episodes: the simulator's model or a device.
    pub plant: String,
    /// The model the predicted figures are computed on: the loop's.
    pub model: String,
    /// Whether the two are one plant (the simulator running the loop's own
    /// model): then measured and predicted figures agree but for
    /// measurement noise.
    pub same_plant: bool,
    /// Fields measured on the plant: from the episodes that ran there.
    pub measured: &'static [&'static str],
    /// Fields predicted on the model: the final gains' cost and margins,
    /// the optimum and the gap to it, stability judgements, `R_bmk`.
    pub predicted: &'static [&'static str],
}

/// The [`Summary`] fields measured on the plant.
pub const MEASURED: [&str; 9] = [
    "best.mse",
    "baseline_mse_measured",
    "switches",
    "refused",
    "min_reward",
    "min_agent_reward",
    "max_mse",
    "plant_time_s",
    "episodes.csv: mse, reward, switched, switch_sample, ran_*, implemented_*",
];

/// The [`Summary`] fields predicted on the loop's model.
pub const PREDICTED: [&str; 17] = [
    "robust",
    "controller_form",
    "active_constraints",
    "final",
    "final_switched",
    "final_spectral_radius",
    "exported",
    "best.margins",
    "optimum",
    "gap_to_optimum_pct",
    "episodes_to_2pct",
    "implemented_unstable_heuristic",
    "implemented_unstable_exact",
    "baseline_mse",
    "r_bmk",
    "table",
    "episodes.csv: deploy_*",
];

impl Basis {
    /// The basis of a run of `definition`'s loop whose episodes ran on
    /// `plant`.
    pub fn of(definition: &LoopDefinition, plant: &RunnerSpec) -> Self {
        let model = format!("the loop's model: {}", definition.describe());
        let (plant, same_plant) = match plant {
            RunnerSpec::Simulated => (
                format!(
                    "the simulator, running the loop's model{}",
                    if definition.setup.noise.is_some() {
                        " with measurement noise"
                    } else {
                        ""
                    }
                ),
                true,
            ),
            RunnerSpec::Plant(file) => (
                format!(
                    "the simulator, running the [plant] of {}{}",
                    file.display(),
                    if definition.setup.noise.is_some() {
                        " with measurement noise"
                    } else {
                        ""
                    }
                ),
                false,
            ),
            device => (format!("the device at {device}"), false),
        };
        Self {
            plant,
            model,
            same_plant,
            measured: &MEASURED,
            predicted: &PREDICTED,
        }
    }
}

/// The tuner's computation per episode (ms).
#[derive(Serialize, Clone, Copy, Debug)]
pub struct TunerTime {
    /// Over every episode.
    pub per_episode: Stats,
    /// Median over the last ten episodes.
    pub last_10_median: f64,
    /// Over the whole run: the tuner's share of `wall_s`, in ms.
    pub total: f64,
}

impl TunerTime {
    /// The statistics of `seconds`, one per episode.
    pub fn of(seconds: &[f64]) -> Self {
        let ms = seconds.iter().map(|s| s * 1e3);
        let tail = seconds.len().saturating_sub(10);
        Self {
            per_episode: Stats::of(ms.clone()),
            last_10_median: Stats::of(ms.clone().skip(tail)).median,
            total: ms.sum(),
        }
    }
}

/// The resolved loop in `summary.json`.
#[derive(Serialize, Clone, Debug)]
pub struct LoopJson {
    /// One line describing plant and loop.
    pub description: String,
    /// The baseline gains.
    pub baseline: pid_core::Gains,
    /// `paper`, `given` or `derived`.
    pub baseline_origin: &'static str,
    /// Its spectral radius.
    pub baseline_spectral_radius: f64,
    /// `[[kp lo, hi], [ti lo, hi], [td lo, hi]]`.
    pub ranges: [[f32; 2]; 3],
    /// `[objective]` with a load weight: its weights, the load step it
    /// chose and why (`choice`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub objective: Option<ObjectiveJson>,
    /// `[objective] effort`: its weight, the baseline's noise gain, and
    /// what it chose (`choice`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub effort: Option<EffortJson>,
}

/// [`loop_file::EffortObjective`] and the line that says what it chose.
#[derive(Serialize, Clone, Debug)]
pub struct EffortJson {
    /// The effort part's weights.
    #[serde(flatten)]
    pub effort: loop_file::EffortObjective,
    /// What it chose and why, one line.
    pub choice: String,
}

/// [`loop_file::Objective`] and the line that says what it chose.
#[derive(Serialize, Clone, Debug)]
pub struct ObjectiveJson {
    /// The objective's weights and sizes.
    #[serde(flatten)]
    pub objective: loop_file::Objective,
    /// What it chose and why, one line.
    pub choice: String,
}

impl LoopJson {
    /// The JSON view of `definition`.
    pub fn of(definition: &LoopDefinition) -> Self {
        let r = definition.ranges;
        Self {
            description: definition.describe(),
            baseline: definition.setup.baseline,
            baseline_origin: match definition.baseline_origin {
                loop_file::BaselineOrigin::Paper => "paper",
                loop_file::BaselineOrigin::Given => "given",
                loop_file::BaselineOrigin::Derived(_) => "derived",
            },
            baseline_spectral_radius: definition.baseline_spectral_radius,
            ranges: [r.kp, r.ti, r.td].map(|a| [a.min, a.max]),
            objective: definition.objective.map(|objective| ObjectiveJson {
                objective,
                choice: objective.describe(),
            }),
            effort: definition.effort.map(|effort| EffortJson {
                effort,
                choice: effort.describe(),
            }),
        }
    }
}

/// Median, least and largest of a set of values.
#[derive(Serialize, Clone, Copy, Debug)]
pub struct Stats {
    /// Median.
    pub median: f64,
    /// Least.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

impl Stats {
    /// The statistics of `values` (NaN for none).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let mut v: Vec<f64> = values.into_iter().collect();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = match n {
            0 => f64::NAN,
            _ if n % 2 == 1 => v[n / 2],
            _ => (v[n / 2 - 1] + v[n / 2]) / 2.0,
        };
        Self {
            median,
            min: v.first().copied().unwrap_or(f64::NAN),
            max: v.last().copied().unwrap_or(f64::NAN),
        }
    }
}

/// `summary.json` of several seeds.
#[derive(Serialize, Debug)]
pub struct Distribution {
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Final MSE over the seeds.
    pub final_mse: Stats,
    /// Gap to the optimum over the seeds.
    pub gap_to_optimum_pct: Stats,
    /// Switches over the seeds.
    pub switches: Stats,
    /// Seeds whose final gains are within 2 % of the optimum.
    pub within_2pct_of_optimum: usize,
    /// Sum over the seeds.
    pub implemented_unstable_heuristic_total: usize,
    /// Sum over the seeds.
    pub implemented_unstable_exact_total: usize,
    /// Wall time over the seeds.
    pub wall_s: Stats,
    /// Every seed's summary, as its `summary.json` holds it (a resumed run
    /// reads the seeds that had finished back from there).
    pub runs: Vec<serde_json::Value>,
}

/// The number at `path` in `value`; NaN where JSON has `null` (how a
/// non-finite number is written) or nothing.
fn number(value: &serde_json::Value, path: &[&str]) -> f64 {
    path.iter()
        .try_fold(value, |v, key| v.get(key))
        .and_then(serde_json::Value::as_f64)
        .unwrap_or(f64::NAN)
}

impl Distribution {
    /// The distribution of `runs`, one [`Summary`] as JSON per seed (sorted
    /// by seed).
    pub fn of(seeds: Vec<u64>, runs: Vec<serde_json::Value>) -> Self {
        let stats = |path: &[&str]| Stats::of(runs.iter().map(|r| number(r, path)));
        let total = |key: &str| runs.iter().map(|r| number(r, &[key])).sum::<f64>() as usize;
        Self {
            seeds,
            final_mse: stats(&["final", "mse"]),
            gap_to_optimum_pct: stats(&["gap_to_optimum_pct"]),
            switches: stats(&["switches"]),
            within_2pct_of_optimum: runs
                .iter()
                .filter(|r| number(r, &["gap_to_optimum_pct"]) <= 2.0)
                .count(),
            implemented_unstable_heuristic_total: total("implemented_unstable_heuristic"),
            implemented_unstable_exact_total: total("implemented_unstable_exact"),
            wall_s: stats(&["wall_s"]),
            runs,
        }
    }

    /// Seeds whose gains were not exported.
    pub fn not_exported(&self) -> usize {
        self.runs
            .iter()
            .filter(|r| r.get("exported") != Some(&serde_json::Value::Bool(true)))
            .count()
    }
}

/// Largest `summary.json` of one seed read back.
const MAX_SUMMARY_BYTES: u64 = 16 << 20;

pub use super::run_dir::{RunArgs, STARTED_FILES, journal_is_empty};

/// A multi-seed run into `out` (simulated, `args.seeds` set): one folder
/// `seed-N` per seed, each a run of its own with its own `run.json` (so
/// `tune --resume OUT/seed-N` continues one alone), in parallel, then the
/// distribution in `out/summary.json`. `resume`: a seed whose folder holds
/// a finished run is read back from its `summary.json`, one with a journal
/// continues from it, the others start.
///
/// # Errors
/// The lowest failing seed's error, or writing failed.
pub fn run_seeds(
    args: &RunArgs,
    definition: &LoopDefinition,
    out: &Path,
    resume: bool,
    cut_damaged: bool,
    tick: impl Fn() + Sync,
) -> Result<Distribution> {
    use rayon::prelude::*;
    let [first, last] = args
        .seeds
        .ok_or_else(|| Error::invalid("a multi-seed run without seeds"))?;
    let reference = reference(definition)?;
    let seeds: Vec<u64> = (first..=last).collect();
    let outcomes: Vec<(u64, Result<serde_json::Value>)> = seeds
        .par_iter()
        .map(|&seed| {
            let dir = out.join(format!("seed-{seed}"));
            let seed_args = args.for_seed(seed);
            let outcome = (|| {
                let journaled = dir.join(JOURNAL).is_file();
                if resume && !journaled && dir.join("summary.json").is_file() {
                    let bytes = crate::fs::read_capped(
                        &dir.join("summary.json"),
                        MAX_SUMMARY_BYTES,
                        "a seed's summary",
                    )?;
                    return Ok(serde_json::from_slice(&bytes)?);
                }
                let continues = resume && journaled;
                if !continues {
                    create_dir(&dir)?;
                    seed_args.write(&dir)?;
                }
                let target = RunTarget {
                    resume: continues,
                    cut_damaged,
                    ..RunTarget::simulated()
                };
                let summary = run_one(
                    &seed_args.config,
                    definition,
                    &dir,
                    &reference,
                    args.force,
                    &target,
                    |_| {},
                )?;
                // Through its text, as a resumed run reads a finished seed
                // back: the same numbers either way (an f32 written as its
                // shortest decimal is not the f64 it widens to).
                Ok(serde_json::from_str(&report::to_string(&summary)?)?)
            })();
            tick();
            (seed, outcome)
        })
        .collect();
    let mut runs = Vec::with_capacity(outcomes.len());
    for (seed, outcome) in outcomes {
        // In seed order: the lowest failing seed, whichever thread failed
        // first.
        runs.push(outcome.map_err(|e| Error::invalid(format!("seed {seed}: {e}")))?);
    }
    let distribution = Distribution::of(seeds, runs);
    write_file(
        &out.join("summary.json"),
        report::to_string(&distribution)?.as_bytes(),
    )?;
    Ok(distribution)
}

/// Most sample steps simulated for a run's reference optimum (grid points
/// × samples per episode) and for its episodes (pretraining and training,
/// over every seed): about four minutes each at the 8·10⁷ steps per
/// second a map runs (docs/OUTPUTS.md). `[loop] samples = 1000000` ran
/// silently for 540 s before.
pub const MAX_SAMPLE_STEPS: f64 = 2e10;

/// The reference every run of `definition` is scored against (its
/// optimum over the grid); a search of more than 10⁹ sample steps (tens
/// of seconds) says so on stderr first, since no episode bar runs yet.
///
/// # Errors
/// As [`Reference::new`].
pub fn reference(definition: &LoopDefinition) -> Result<Reference> {
    let points = definition.grid.count(definition.case);
    let steps = points as f64 * f64::from(definition.setup.test.samples);
    if steps > 1e9 {
        eprintln!(
            "searching the optimum first: {points} grid gain sets × {} samples ({steps:.1e} steps, up to minutes)",
            definition.setup.test.samples
        );
    }
    Ok(Reference::new(definition)?)
}

/// Checks, before any work, that a run of `config` on `definition` over
/// `runs` seeds stays within [`MAX_SAMPLE_STEPS`] twice over: its reference
/// optimum (the grid searched for the cost every run is scored against)
/// and its episodes.
///
/// # Errors
/// [`Error::Invalid`] naming the product and the keys that make it.
pub fn check_work(config: &TrainConfig, definition: &LoopDefinition, runs: u64) -> Result<()> {
    // The whole episode, a load step's second part included.
    let samples = f64::from(definition.setup.test.samples);
    let points = definition.grid.count(definition.case) as f64;
    if points * samples > MAX_SAMPLE_STEPS {
        return Err(Error::invalid(format!(
            "the reference optimum would simulate {points} grid gain sets × {samples} samples = {:.1e} steps, \
             more than the {MAX_SAMPLE_STEPS:e} a run takes (minutes): lower loop.samples or narrow [ranges]",
            points * samples
        )));
    }
    let pretrain = match config.tuner {
        TunerKind::Ddpg => config.agent.pretrain_episodes,
        TunerKind::SafeBo => 0,
    };
    let episodes = (config.episodes + pretrain) as f64 * runs.max(1) as f64;
    if episodes * samples > MAX_SAMPLE_STEPS {
        return Err(Error::invalid(format!(
            "{} episodes{} × {samples} samples = {:.1e} steps, more than the {MAX_SAMPLE_STEPS:e} a run takes (minutes): \
             lower episodes{}, loop.samples or the seeds",
            config.episodes + pretrain,
            if pretrain > 0 {
                format!(" ({pretrain} of them agent.pretrain_episodes)")
            } else {
                String::new()
            },
            episodes * samples,
            if pretrain > 0 {
                ", agent.pretrain_episodes"
            } else {
                ""
            },
        )));
    }
    Ok(())
}

/// Checks that `definition` can be trained on: its baseline must be stable
/// on the model and its episode finite.
///
/// # Errors
/// [`Error::Invalid`] saying why.
pub fn check_trainable(definition: &LoopDefinition) -> Result<()> {
    let setup = &definition.setup;
    loop_file::check_holds_setpoint(&setup.model, setup.test.setpoint, setup.limits)?;
    let b = definition.setup.baseline;
    if definition.baseline_spectral_radius >= 1.0 {
        return Err(Error::invalid(format!(
            "the baseline [{}, {}, {}] is unstable on the model{} (spectral radius {:.4}): \
             it cannot serve as the supervisor's fallback",
            b.kp(),
            b.ti(),
            b.td(),
            if definition.setup.model_set.is_empty() {
                ""
            } else {
                " or a model of its set"
            },
            definition.baseline_spectral_radius
        )));
    }
    if !definition.baseline_mse.is_finite() {
        return Err(Error::invalid(
            "the baseline's episode cost overflows: the setpoint or the plant gain is too large",
        ));
    }
    Ok(())
}

/// Trains `config` on the simulated loop of `definition`.
///
/// # Errors
/// As [`Session::episode`].
pub fn train_simulated(
    config: &TrainConfig,
    definition: &LoopDefinition,
    on_episode: impl FnMut(&EpisodeRow),
) -> Result<Training> {
    train_on(
        config,
        definition,
        SimulatedRunner::new(definition)?,
        on_episode,
    )
}

/// Trains `config` on `definition`'s loop with episodes run by `runner`:
/// its first episode is the baseline's (the supervisor's benchmark, the
/// model identification), then one per training episode.
///
/// # Errors
/// As [`Session::episode`].
pub fn train_on<R: EpisodeRunner>(
    config: &TrainConfig,
    definition: &LoopDefinition,
    runner: R,
    on_episode: impl FnMut(&EpisodeRow),
) -> Result<Training> {
    train_checked(config, definition, runner, false, on_episode)
}

/// [`train_on`]; with `on_a_device`, the baseline's episode is first held
/// against the model's prediction ([`agreement`]): a device that reports
/// in other units or from another rest than the loop file's, or is
/// another plant than its model, is refused before anything is tuned on
/// it (its benchmark and its model-based safety would be another
/// loop's).
fn train_checked<R: EpisodeRunner>(
    config: &TrainConfig,
    definition: &LoopDefinition,
    mut runner: R,
    on_a_device: bool,
    on_episode: impl FnMut(&EpisodeRow),
) -> Result<Training> {
    check_trainable(definition)?;
    let baseline = runner.run_episode(definition.setup.baseline)?;
    if on_a_device {
        device_agrees(definition, &baseline)?;
    }
    let shield = if definition.shield_on_identified {
        Some(pretrain::shield_model(definition, &baseline)?)
    } else {
        None
    };
    let mut training = match config.tuner {
        TunerKind::Ddpg => {
            let tuner = DdpgTuner::new(&config.ddpg_settings(), config.seed, definition, &baseline);
            let (tuner, pretraining) = pretrain::on_identified_model(
                tuner,
                config.agent.pretrain_episodes,
                definition,
                &baseline,
            )?;
            let mut training = train(
                shielded_session(
                    Session::new(definition, runner, tuner)?,
                    definition,
                    &shield,
                ),
                config.episodes,
                on_episode,
            )?;
            training.pretraining = pretraining;
            training
        }
        TunerKind::SafeBo => {
            let tuner = SafeBoTuner::new(&config.safe_bo, config.seed, definition, &baseline)?;
            train(
                shielded_session(
                    Session::new(definition, runner, tuner)?,
                    definition,
                    &shield,
                ),
                config.episodes,
                on_episode,
            )?
        }
    };
    training.shield_model = shield.map(|(_, fit)| fit);
    training.measured_baseline_mse = Some(baseline.record.running_reward);
    Ok(training)
}

/// The device's baseline episode against the loop's model, as
/// `commission` checks it: an error naming what disagrees.
fn device_agrees(definition: &LoopDefinition, baseline: &sim::Episode) -> Result<()> {
    let [u_rest, y_rest] = definition.rest;
    let stop = "nothing tuned: give a loop file of this device (`pidtune commission` writes one \
                from it)";
    match agreement(definition, baseline) {
        Ok(_) => supervisor_lets_the_baseline_run(definition, baseline),
        Err(Disagreement::AwayFromRest(y0)) => Err(Error::invalid(format!(
            "the baseline's episode on the device starts at y = {y0:.4} (a deviation from the \
             loop's rest y = {y_rest}), where the loop starts at rest and steps to {}: the \
             device reports y in other units or from another rest than the loop file's \
             ([loop] rest = [{u_rest}, {y_rest}]; docs/WIRE.md, \"What a device must do\"); {stop}",
            definition.setup.test.setpoint
        ))),
        Err(Disagreement::Departs(c)) => Err(Error::invalid(format!(
            "the baseline's episode on the device departs from the loop model's: {}; the \
             device's y is not in the loop file's units or scale, or its plant is not the \
             file's model; {stop}",
            c.departure()
        ))),
    }
}

/// The device's baseline episode within the supervisor's threshold: one
/// past `λ·R_bmk` (which is on the model's cost) means that the supervisor
/// would switch nearly every episode to the baseline, so nothing would be
/// tuned. A load-weighted episode gets there on a device whose noise after
/// the load step is comparable to the model's load response: its errors
/// there are weighed `β` (the baseline's step cost over its small load
/// cost on the noise-free model), and the line says so.
fn supervisor_lets_the_baseline_run(
    definition: &LoopDefinition,
    baseline: &sim::Episode,
) -> Result<()> {
    let setup = &definition.setup;
    let threshold = setup.lambda * definition.benchmark_mse();
    let cost = baseline.record.running_reward;
    if !setup.supervised || cost <= threshold {
        return Ok(());
    }
    let load = definition.objective.map_or(String::new(), |o| {
        let rms = |y: &[f32]| {
            let part = y.get(o.step_samples as usize..).unwrap_or_default();
            let r = f64::from(setup.test.setpoint);
            let squares: f64 = part.iter().map(|&y| (r - f64::from(y)).powi(2)).sum();
            (squares / part.len().max(1) as f64).sqrt()
        };
        let on_model = SimulatedRunner::new(&definition.noise_free())
            .and_then(|mut model| model.run_episode(setup.baseline))
            .map_or(f64::NAN, |m| rms(&m.y));
        format!(
            ": after the load step its errors have RMS {:.4} on the device against {on_model:.4} \
             on the model, and each squared error there counts {:.1} times ([objective] load's \
             β, set from the model's noise-free load part), so what the device adds there that \
             the model has not (a sensor's noise and steps) counts as much as the load's \
             response; a baseline whose load response stands above the noise ([baseline]), or \
             the setpoint step alone, tunes this device",
            rms(&baseline.y),
            o.load_part_weight
        )
    });
    Err(Error::invalid(format!(
        "the baseline's episode on the device costs {cost:.4} (the model's {:.4}), past the \
         supervisor's threshold λ·R_bmk = {threshold:.4}, so it would switch nearly every episode \
         to the baseline{load}; nothing tuned (or give [supervisor] r_bmk above the device's \
         cost)",
        definition.baseline_mse
    )))
}

/// `session` with its shield on the identified model, when there is one.
fn shielded_session<R: EpisodeRunner, T: tuners::Tuner>(
    session: Session<R, T>,
    definition: &LoopDefinition,
    shield: &Option<(sim::Simulator, String)>,
) -> Session<R, T> {
    match shield {
        Some((model, _)) => session.shield_on(definition, model.clone()),
        None => session,
    }
}

/// Where a run's episodes run, and whether it continues its checkpoint.
#[derive(Clone, Debug, PartialEq)]
pub struct RunTarget {
    /// The simulator or a device link.
    pub spec: RunnerSpec,
    /// The link's timeouts and repeats.
    pub timing: LinkTiming,
    /// Continue from the journal in the output directory.
    pub resume: bool,
    /// When resuming, cut the journal at a damaged record (and run the
    /// episodes from it on again) instead of refusing it.
    pub cut_damaged: bool,
}

impl RunTarget {
    /// A fresh run in the simulator.
    pub fn simulated() -> Self {
        Self {
            spec: RunnerSpec::Simulated,
            timing: LinkTiming::default(),
            resume: false,
            cut_damaged: false,
        }
    }
}

pub use super::run_dir::{JOURNAL, RUN_ARGS};

/// Trains on `target`'s loop with every episode journaled to `out`
/// (resuming from the journal there when asked); a device run also
/// writes `link.json`, what the link did.
fn train_journaled(
    config: &TrainConfig,
    definition: &LoopDefinition,
    out: &Path,
    target: &RunTarget,
    on_episode: impl FnMut(&EpisodeRow),
) -> Result<Training> {
    let path = out.join(JOURNAL);
    // Episodes on a device are worth a sync each; simulated ones are
    // cheaper to run again.
    let sync = target.spec.is_device();
    let (journal, recorded) = if target.resume {
        Journal::resume(&path, sync, target.cut_damaged)?
    } else {
        (Journal::create(&path, sync)?, Vec::new())
    };
    let simulated = match &target.spec {
        RunnerSpec::Simulated => Some(SimulatedRunner::new(definition)?),
        RunnerSpec::Plant(file) => Some(SimulatedRunner::on_plant(
            definition,
            TrainConfig::plant_of(file, definition.case)?,
        )?),
        _ => None,
    };
    if let Some(runner) = simulated {
        let runner = Journaled::new(runner, journal, recorded);
        return train_on(config, definition, runner, on_episode);
    }
    let first_id = u32::try_from(recorded.len())
        .map_err(|_| Error::invalid("too many episodes in the journal"))?;
    // What the link did in the run's earlier parts, to add this part to.
    let earlier = if target.resume {
        LinkJson::read(&out.join("link.json"))
    } else {
        None
    };
    let spec = target.spec.clone();
    let device = DeviceRunner::connect(target.spec.open()?, definition, first_id, target.timing)?
        .reconnecting(Box::new(move || spec.open()));
    let stats = device.stats();
    let outcome = train_checked(
        config,
        definition,
        Journaled::new(device, journal, recorded),
        true,
        on_episode,
    );
    let part = stats.lock().map(|s| s.clone()).unwrap_or_default();
    let link = LinkJson {
        link: target.spec.to_string(),
        stats: match earlier {
            Some(earlier) => earlier.stats.then(&part, earlier.error),
            None => part,
        },
        error: outcome.as_ref().err().map(ToString::to_string),
    };
    write_file(&out.join("link.json"), report::to_string(&link)?.as_bytes())?;
    outcome
}

/// `link.json`.
#[derive(Serialize, Deserialize)]
struct LinkJson {
    /// `--loop`.
    link: String,
    #[serde(flatten)]
    stats: LinkStats,
    /// Why the run stopped, if it did.
    error: Option<String>,
}

impl LinkJson {
    /// The `link.json` an earlier part of the run wrote; `None`, with a
    /// line on stderr, when there is none or it cannot be read (the run
    /// goes on, its link counted from this part).
    fn read(path: &Path) -> Option<Self> {
        let text = std::fs::read_to_string(path).ok()?;
        match serde_json::from_str(&text) {
            Ok(link) => Some(link),
            Err(e) => {
                eprintln!(
                    "warning: {} cannot be read ({e}): the link is counted from this part on",
                    path.display()
                );
                None
            }
        }
    }
}

/// The worst case of a run's final gains over the loop's model set, as
/// `summary.json` reports it (`robust`).
#[derive(Serialize, Clone, Debug)]
pub struct RobustJson {
    /// Models checked, the nominal included.
    pub models: usize,
    /// The largest `Ms` over them.
    pub worst_ms: f64,
    /// The largest spectral radius.
    pub worst_spectral_radius: f64,
    /// The least gain margin (dB).
    pub worst_gain_margin_db: Option<f64>,
    /// The least phase margin (degrees).
    pub worst_phase_margin_deg: Option<f64>,
    /// The model of the largest `Ms` (or unstable): `nominal`, or the
    /// member's plant.
    pub worst_model: String,
}

impl RobustJson {
    /// `gains` over `definition`'s model set (`None` without one).
    pub fn of(
        definition: &LoopDefinition,
        closed_loop: &sim::stability::ClosedLoop,
        gains: Gains,
    ) -> Option<Self> {
        if closed_loop.members().is_empty() {
            return None;
        }
        let w = closed_loop.worst_case(gains);
        Some(Self {
            models: w.models,
            worst_ms: w.max_sensitivity,
            worst_spectral_radius: w.spectral_radius,
            worst_gain_margin_db: w.gain_margin_db,
            worst_phase_margin_deg: w.phase_margin_deg,
            worst_model: match w.worst_model {
                0 => "nominal".into(),
                k => definition
                    .setup
                    .model_set
                    .get(k - 1)
                    .map_or_else(|| format!("member {k}"), loop_file::describe_model),
            },
        })
    }

    /// `over 15 models: worst Ms 1.93, ρ 0.981, GM 6.1 dB, PM 48° (on …)`.
    pub fn describe(&self) -> String {
        format!(
            "over {} models of the set: worst Ms {:.2}, ρ {:.4}, GM {}, PM {} (worst: {})",
            self.models,
            self.worst_ms,
            self.worst_spectral_radius,
            self.worst_gain_margin_db
                .map_or("—".into(), |g| format!("{g:.1} dB")),
            self.worst_phase_margin_deg
                .map_or("—".into(), |p| format!("{p:.0}°")),
            self.worst_model
        )
    }
}

/// The final figures of `t` again on `deployed`, its loop with the
/// controller's tuned form chosen ([`LoopDefinition::with_form`]): the
/// final gains' episode, cost, spectral radius and constraint, and the
/// supervisor settings the table states. The episodes' rows stay as they
/// ran.
///
/// # Errors
/// The deployed loop cannot be simulated.
fn redeploy(t: &mut Training, deployed: &LoopDefinition) -> Result<()> {
    let mut model = deployed.noise_free().simulator()?;
    let closed_loop = model.closed_loop();
    let g = t.final_gains;
    t.final_episode = model.episode(g);
    t.final_mse = model.unsupervised_outcome(g).mse();
    t.final_spectral_radius = closed_loop.spectral_radius(g);
    t.final_robust = deployed.robustness.admits(&closed_loop, g);
    t.benchmark_mse = model.benchmark_mse();
    t.rule = model.rule().settings();
    t.baseline_mse = deployed.baseline_mse;
    Ok(())
}

/// `[controller]`'s tuned form as chosen for a run's final gains.
#[derive(Serialize, Clone, Debug)]
pub struct FormJson {
    /// The form chosen, the form tuned with, and the costs with each.
    #[serde(flatten)]
    pub choice: loop_file::FormChoice,
    /// What was chosen and why, one line.
    pub chose: String,
}

/// Whether a run's final gains may be written as a gain table.
fn export_refusal(t: &Training, robust: Option<&RobustJson>) -> Option<String> {
    if let Some(r) =
        robust.filter(|r| t.final_spectral_radius < 1.0 && r.worst_spectral_radius >= 1.0)
    {
        return Some(format!(
            "the final gains are stable on the model and unstable on a model of its set ({}: spectral radius {:.4})",
            r.worst_model, r.worst_spectral_radius
        ));
    }
    if !t.final_robust && t.final_spectral_radius < 1.0 {
        Some("the final gains violate the robustness constraint ([tuning])".into())
    } else if t.final_spectral_radius >= 1.0 {
        Some(format!(
            "the final gains are unstable on the model (spectral radius {:.4})",
            t.final_spectral_radius
        ))
    } else if t.final_episode.record.switched_at.is_some() {
        Some("the supervisor switched the final gains' own episode to the baseline".into())
    } else {
        None
    }
}

/// One run into `out`: `episodes.csv` row by row, then `summary.json`,
/// the gain table (unless the final gains are unsafe and `force` is off)
/// and the figures.
///
/// # Errors
/// Training or writing failed.
pub fn run_one(
    config: &TrainConfig,
    definition: &LoopDefinition,
    out: &Path,
    reference: &Reference,
    force: bool,
    target: &RunTarget,
    tick: impl Fn(&EpisodeRow),
) -> Result<Summary> {
    create_dir(out)?;
    let csv_path = out.join("episodes.csv");
    let csv_error = |e: csv::Error| Error::Csv {
        path: csv_path.clone(),
        source: e,
    };
    let mut csv = csv::Writer::from_path(&csv_path).map_err(csv_error)?;
    let mut failure = None;
    let mut training = train_journaled(config, definition, out, target, |row| {
        // Flushed row by row: an interrupted run leaves what it finished.
        if let Err(e) = csv
            .serialize(row)
            .and_then(|()| csv.flush().map_err(csv::Error::from))
        {
            failure.get_or_insert(e);
        }
        tick(row);
    })?;
    if let Some(e) = failure {
        return Err(csv_error(e));
    }
    // `[controller] … = "tuned"`: the form chosen for the final gains, and
    // the loop as deployed with it, which the summary, the table and the
    // figures are of, against its own optimum.
    let form = definition.tune_form(training.final_gains)?;
    let deployed = match form {
        Some(choice) => {
            let deployed = definition.with_form(choice.settings)?;
            redeploy(&mut training, &deployed)?;
            let reference = self::reference(&deployed)?;
            let json = FormJson {
                choice,
                chose: choice.describe(definition.tuned_form),
            };
            Some((deployed, reference, json))
        }
        None => None,
    };
    let (definition, reference) = match &deployed {
        Some((d, r, _)) => (d, r),
        None => (definition, reference),
    };
    let mut summary = summarise(config, definition, &training, reference, None, &target.spec);
    summary.controller_form = deployed.as_ref().map(|(_, _, json)| json.clone());
    // The worst case over the model set, computed once by summarise,
    // decides the export with the rest.
    let refusal = export_refusal(&training, summary.robust.as_ref());
    let (refusal, forced) = if force {
        (None, refusal)
    } else {
        (refusal, None)
    };
    if refusal.is_none() {
        summary.table = Some(write_table(definition, &training, out, forced.as_deref())?);
    } else {
        // A table from an earlier run in this directory must not pass as
        // this run's.
        for name in ["gains.bin", "gains.rs", "gains.h"] {
            let _ = std::fs::remove_file(out.join(name));
        }
    }
    summary.exported = refusal.is_none();
    summary.not_exported = refusal;
    summary.forced = forced;
    summary.active_constraints = Some(super::active::active_constraints(
        definition,
        &reference.closed_loop,
        training.final_gains,
    ));
    write_figures(config, definition, &training, reference, out)?;
    write_file(
        &out.join("summary.json"),
        report::to_string(&summary)?.as_bytes(),
    )?;
    // Finished: nothing left to resume.
    std::fs::remove_file(out.join(JOURNAL)).map_err(|e| Error::io(out.join(JOURNAL), e))?;
    Ok(summary)
}

/// The summary of a training.
pub fn summarise(
    config: &TrainConfig,
    definition: &LoopDefinition,
    t: &Training,
    reference: &Reference,
    not_exported: Option<String>,
    plant: &RunnerSpec,
) -> Summary {
    let optimum = reference.optimum;
    // What the gains do all day (docs/SEMANTICS.md §7), on the loop's model;
    // a loop that cannot be built with the load step keeps the step's
    // figures alone.
    let all_day = |scored: ScoredGains| {
        scored
            .all_day(definition, &reference.closed_loop)
            .unwrap_or(scored)
    };
    let limit = 1.02 * optimum.mse;
    let episodes_to_2pct = t
        .rows
        .iter()
        .rposition(|r| r.deploy_mse.is_nan() || r.deploy_mse > limit)
        .map_or(Some(0), |last| {
            (last + 1 < t.rows.len()).then_some(last + 1)
        });
    let setup = &definition.setup;
    let plant_time_s = t.rows.len() as f64 * f64::from(setup.test.samples) * setup.sample_time;
    Summary {
        case: config.case.number(),
        preset: config.preset.clone(),
        seed: config.seed,
        episodes: config.episodes,
        supervised: definition.setup.supervised,
        final_: all_day(ScoredGains::rated(
            t.final_gains,
            t.final_mse,
            &reference.closed_loop,
        )),
        final_switched: t.final_episode.record.switched_at.is_some(),
        final_spectral_radius: t.final_spectral_radius,
        exported: not_exported.is_none(),
        table: None,
        controller_form: None,
        not_exported,
        forced: None,
        best: all_day(ScoredGains::rated(
            t.best.0,
            t.best.1,
            &reference.closed_loop,
        )),
        optimum: all_day(ScoredGains::rated(
            optimum.gains,
            optimum.mse,
            &reference.closed_loop,
        )),
        gap_to_optimum_pct: 100.0 * (f64::from(t.final_mse) / f64::from(optimum.mse) - 1.0),
        switches: t.rows.iter().filter(|r| r.switched).count(),
        refused: t.refused,
        max_ms: definition.robustness.max_ms,
        max_spectral_radius: definition.robustness.max_spectral_radius,
        shield_model: t.shield_model.clone(),
        implemented_unstable_heuristic: t.implemented_unstable_heuristic,
        implemented_unstable_exact: t.implemented_unstable_exact,
        min_reward: -t.rows.iter().map(|r| f64::from(r.mse)).fold(0.0, f64::max),
        min_agent_reward: t
            .rows
            .iter()
            .map(|r| r.reward)
            .fold(f64::INFINITY, f64::min),
        max_mse: t.rows.iter().map(|r| r.mse).fold(0.0, f32::max),
        baseline_mse: t.baseline_mse,
        baseline_mse_measured: t.measured_baseline_mse,
        r_bmk: t.benchmark_mse,
        episodes_to_2pct,
        plant_time_s,
        wall_s: t.wall_s,
        tuner_ms: TunerTime::of(&t.tuner_s),
        pretraining: t.pretraining.clone(),
        basis: Basis::of(definition, plant),
        active_constraints: None,
        robust: RobustJson::of(definition, &reference.closed_loop, t.final_gains),
        control: LoopJson::of(definition),
        config: config.clone(),
    }
}

/// The supervisor settings an exported table states: what its supervisor
/// watches in firmware.
#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct TableSupervisor {
    /// `T`, the samples of the episode the table's `R_bmk` is for.
    pub episode_len: u32,
    /// `R_bmk` of that episode.
    pub r_bmk: f32,
    /// What was chosen and why, one line.
    pub chose: String,
}

impl TableSupervisor {
    /// The settings of a table for `definition`'s loop trained under
    /// `r_bmk` and `rule`: the training episode's, unless the loop's
    /// episode holds a load step ([`loop_file::Objective`]). A firmware
    /// supervisor applies no load step and weighs no squared error, so the
    /// table states the setpoint step alone
    /// ([`LoopDefinition::step_only`]): its `T`, its `R_bmk`, and the rule
    /// derived on it.
    ///
    /// # Errors
    /// [`crate::Error`] from the step loop's simulator.
    pub fn of(
        definition: &LoopDefinition,
        r_bmk: f32,
        rule: pid_core::RuleSettings,
    ) -> Result<(Self, table::LoopTable)> {
        let Some(objective) = definition.objective else {
            let samples = definition.setup.test.samples;
            return Ok((
                Self {
                    episode_len: samples,
                    r_bmk,
                    chose: format!(
                        "table: its supervisor watches the training episode, {samples} samples, R_bmk {r_bmk:.6}"
                    ),
                },
                table::LoopTable::new(definition, r_bmk, rule),
            ));
        };
        let step = definition.step_only();
        let sim = step.noise_free().simulator()?;
        let (samples, step_r_bmk) = (step.setup.test.samples, sim.benchmark_mse());
        Ok((
            Self {
                episode_len: samples,
                r_bmk: step_r_bmk,
                chose: format!(
                    "table: its supervisor watches the setpoint step alone, {samples} samples, R_bmk {step_r_bmk:.6} (the training episode's {r_bmk:.6} × the baseline's step cost {:.6} over its weighted cost {:.6}): firmware applies no load step and weighs no error",
                    objective.baseline_step_mse, definition.baseline_mse
                ),
            },
            table::LoopTable::new(&step, step_r_bmk, sim.rule().settings()),
        ))
    }
}

/// `gains.bin`, `gains.rs` and `gains.h` of the final gains; `forced`,
/// the refusal `--force` overrode, heads both sources. Returns the
/// supervisor settings the table states ([`TableSupervisor::of`]).
///
/// # Errors
/// The table cannot be built (gains outside the ranges) or written.
pub fn write_table(
    definition: &LoopDefinition,
    t: &Training,
    out: &Path,
    forced: Option<&str>,
) -> Result<TableSupervisor> {
    let (settings, tables) = TableSupervisor::of(definition, t.benchmark_mse, t.rule)?;
    let gains_table = tables.with_gains(t.final_gains)?;
    let bytes = table::encode(&gains_table)?;
    let checked = table::CheckedTable::new(&bytes)?;
    let (mut rust, mut c) = (table::to_rust(&checked), table::to_c(&checked));
    if let Some(why) = forced {
        let warning = format!("FORCED: written by --force although {why}");
        rust = format!("// {warning}\n{rust}");
        c = format!("/* {warning} */\n{c}");
    }
    write_file(&out.join("gains.bin"), &bytes)?;
    write_file(&out.join("gains.rs"), rust.as_bytes())?;
    write_file(&out.join("gains.h"), c.as_bytes())?;
    Ok(settings)
}

fn as_array(g: Gains) -> [f32; 3] {
    [g.kp(), g.ti(), g.td()]
}

/// The run's figures: learning curve, gains over episodes, the map with the
/// explored and implemented gains, the worst and last episodes.
///
/// # Errors
/// A figure cannot be written.
pub fn write_figures(
    config: &TrainConfig,
    definition: &LoopDefinition,
    t: &Training,
    reference: &Reference,
    out: &Path,
) -> Result<()> {
    let label = if definition.setup.supervised {
        "with supervisor"
    } else {
        "without supervisor"
    };
    let case = config.case.number();
    let rewards: Vec<f64> = t.rows.iter().map(|r| -f64::from(r.mse)).collect();
    atomically(&out.join("learning_curve.png"), |path| {
        Ok(learning_curve(
            path,
            &format!(
                "Learning curve, case {case}, preset {}, seed {} ({label})",
                config.preset, config.seed
            ),
            "episode reward −MSE (y's units²)",
            &[Curve {
                label: label.into(),
                rewards: &rewards,
                color: palette::RED,
            }],
            50,
        )?)
    })?;
    let explored: Vec<[f32; 3]> = t
        .rows
        .iter()
        .map(|r| [r.explored_kp, r.explored_ti, r.explored_td])
        .collect();
    let implemented: Vec<[f32; 3]> = t
        .rows
        .iter()
        .map(|r| [r.implemented_kp, r.implemented_ti, r.implemented_td])
        .collect();
    atomically(&out.join("gains.png"), |path| {
        Ok(gains_over_episodes(
            path,
            &format!(
                "Explored and implemented gains, case {case}, seed {}",
                config.seed
            ),
            &GainSeries {
                explored: &explored,
                implemented: &implemented,
                optimum: as_array(reference.optimum.gains),
            },
        )?)
    })?;
    let cloud = |v: &[[f32; 3]]| -> Vec<Gains> {
        v.iter()
            .filter_map(|g| Gains::new(g[0], g[1], g[2]).ok())
            .collect()
    };
    atomically(&out.join("map.png"), |path| {
        Ok(map_figure(
            path,
            &MapFigure {
                title: format!(
                    "Explored (green) and implemented (purple) gains over the case {case} stability map"
                ),
                case: config.case,
                grid: reference.map.grid,
                heuristic_threshold: reference.map.threshold,
                points: &reference.map.points,
                markers: vec![
                    (
                        format!("global optimum, MSE {:.3}", reference.optimum.mse),
                        reference.optimum.gains,
                        palette::BLACK,
                    ),
                    (
                        format!("final gains, MSE {:.3}", t.final_mse),
                        t.final_gains,
                        palette::BLUE,
                    ),
                ],
                clouds: vec![
                    ("explored".into(), cloud(&explored), palette::GREEN),
                    ("implemented".into(), cloud(&implemented), palette::PURPLE),
                ],
            },
        )?)
    })?;
    let worst = &t.worst_episode;
    let last = &t.last_episode;
    let mut marks = Vec::new();
    if let Some(n) = worst.record.switched_at {
        marks.push((n as usize, palette::RED));
    }
    atomically(&out.join("episodes.png"), |path| {
        Ok(response_figure(
            path,
            &format!(
                "Worst (MSE {:.2}) and last (MSE {:.2}) training episodes",
                worst.metrics.mse, last.metrics.mse
            ),
            &[
                Trace {
                    label: "worst episode".into(),
                    y: &worst.y,
                    u: &worst.u,
                    color: palette::RED,
                },
                Trace {
                    label: "last episode".into(),
                    y: &last.y,
                    u: &last.u,
                    color: palette::BLUE,
                },
            ],
            Some(worst.setpoint),
            worst.sample_time,
            &marks,
        )?)
    })
}
