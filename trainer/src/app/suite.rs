//! `suite`: a batch of standard PID benchmark processes (after Åström &
//! Hägglund's test batch), each tuned with and without the robustness
//! constraint and compared with the derived baseline, AMIGO and SIMC.

use super::tradeoff::{RulesAtMs, rules_at_ms};
use super::tune::{summarise, train_simulated};
use super::tuning_rules::rules;
use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::fs::{atomically, create_dir, write_file};
use crate::plot::{SuitePanel, suite_figure};
use crate::report::{self, Robustness, ScoredGains};
use loop_file::Reference;
use loop_file::{LoopFile, LoopKeys, PlantSpec, TuningKeys};
use rayon::prelude::*;
use serde::Serialize;
use sim::{Case, Metrics};
use std::path::Path;
use std::time::Instant;

/// One process of the batch: its model and its loop's sample time.
#[derive(Clone, Debug)]
pub struct Process {
    /// Short name.
    pub name: &'static str,
    /// What it stands for.
    pub description: &'static str,
    /// The plant.
    pub plant: PlantSpec,
    /// `Δt` (s).
    pub sample_time: f64,
}

impl Process {
    /// The process's loop file: its plant and `Δt`, a unit setpoint,
    /// `u ∈ [−5, 5]`, everything else derived (docs/LOOP.md).
    pub fn loop_file(&self) -> LoopFile {
        LoopFile {
            plant: Some(self.plant.clone()),
            control: LoopKeys {
                sample_time: Some(self.sample_time),
                setpoint: Some(1.0),
                u_limits: Some([-5.0, 5.0]),
                ..LoopKeys::default()
            },
            ..LoopFile::default()
        }
    }
}

fn tf(num: &[f64], den: &[f64], dead_time: f64) -> PlantSpec {
    PlantSpec::Tf {
        num: num.to_vec(),
        den: den.to_vec(),
        dead_time,
    }
}

/// `(s + 1)^n`, highest power first.
fn lag_power(n: usize) -> Vec<f64> {
    (0..n).fold(vec![1.0], |p, _| {
        let mut next = vec![0.0; p.len() + 1];
        for (i, c) in p.iter().enumerate() {
            next[i] += c;
            next[i + 1] += c;
        }
        next
    })
}

/// `Π (α^k s + 1)` for `k = 0..4`.
fn alpha_lags(alpha: f64) -> Vec<f64> {
    (0..4).fold(vec![1.0], |p, k| {
        let a = alpha.powi(k);
        let mut next = vec![0.0; p.len() + 1];
        for (i, c) in p.iter().enumerate() {
            next[i] += a * c;
            next[i + 1] += c;
        }
        next
    })
}

/// The batch: from lag- to delay-dominant first order, second order,
/// high-order lags, the four-pole α-lag, a non-minimum-phase zero, an
/// integrator with lag and delay, a lightly damped plant, a fractional
/// delay. Every process has unit gain, a unit setpoint and `u ∈ [−5, 5]`;
/// its episode length is derived (docs/LOOP.md).
pub fn batch() -> Vec<Process> {
    let fopdt = |time_constant, dead_time| PlantSpec::Fopdt {
        gain: 1.0,
        time_constant,
        dead_time,
    };
    vec![
        Process {
            name: "fopdt-lag",
            description: "e^(−s)/(10s + 1): lag-dominant",
            plant: fopdt(10.0, 1.0),
            sample_time: 0.2,
        },
        Process {
            name: "fopdt-balanced",
            description: "e^(−s)/(s + 1): balanced",
            plant: fopdt(1.0, 1.0),
            sample_time: 0.1,
        },
        Process {
            name: "fopdt-delay",
            description: "e^(−5s)/(s + 1): delay-dominant",
            plant: fopdt(1.0, 5.0),
            sample_time: 0.25,
        },
        Process {
            name: "sopdt",
            description: "e^(−s)/((2s + 1)(0.5s + 1))",
            plant: PlantSpec::Sopdt {
                gain: 1.0,
                time_constants: Some([2.0, 0.5]),
                omega: None,
                zeta: None,
                dead_time: 1.0,
            },
            sample_time: 0.1,
        },
        Process {
            name: "lag3",
            description: "1/(s + 1)³",
            plant: tf(&[1.0], &lag_power(3), 0.0),
            sample_time: 0.1,
        },
        Process {
            name: "lag8",
            description: "1/(s + 1)⁸",
            plant: tf(&[1.0], &lag_power(8), 0.0),
            sample_time: 0.25,
        },
        Process {
            name: "alpha-lag",
            description: "1/((s + 1)(0.5s + 1)(0.25s + 1)(0.125s + 1))",
            plant: tf(&[1.0], &alpha_lags(0.5), 0.0),
            sample_time: 0.05,
        },
        Process {
            name: "nonminimum-phase",
            description: "(1 − 0.5s)/(s + 1)³",
            plant: tf(&[-0.5, 1.0], &lag_power(3), 0.0),
            sample_time: 0.1,
        },
        Process {
            name: "integrating",
            description: "e^(−s)/(s(s + 1))",
            plant: PlantSpec::Integrating {
                gain: 1.0,
                lag: 1.0,
                dead_time: 1.0,
            },
            sample_time: 0.1,
        },
        Process {
            name: "oscillatory",
            description: "e^(−0.5s)/(s² + 0.4s + 1): ζ = 0.2",
            plant: PlantSpec::Sopdt {
                gain: 1.0,
                time_constants: None,
                omega: Some(1.0),
                zeta: Some(0.2),
                dead_time: 0.5,
            },
            sample_time: 0.1,
        },
        Process {
            name: "fractional-delay",
            description: "e^(−2.3s)/(5s + 1) at Δt = 0.5 s: 4.6 samples",
            plant: fopdt(5.0, 2.3),
            sample_time: 0.5,
        },
    ]
}

/// One tuning of a process: the run's figures and its reference.
#[derive(Serialize, Clone, Debug)]
pub struct Tuned {
    /// The `Ms` bound, if any.
    pub max_ms: Option<f64>,
    /// The final gains, MSE and margins.
    #[serde(rename = "final")]
    pub final_: ScoredGains,
    /// The same-settings optimum.
    pub optimum: ScoredGains,
    /// `100 (final / optimum − 1)`.
    pub gap_to_optimum_pct: f64,
    /// The step-test figures of the run's last episode (the final gains'
    /// own episode: IAE, overshoot, settling time, …).
    pub final_episode: Metrics,
    /// First episode from which every later deployable gain set is within
    /// 2 % of the optimum (`summary.json`'s `episodes_to_2pct`).
    pub episodes_to_2pct: Option<usize>,
    /// Supervisor switches.
    pub switches: usize,
    /// Refused proposals.
    pub refused: usize,
    /// Episodes whose implemented gains had `ρ ≥ 1`.
    pub implemented_unstable_exact: usize,
    /// SIMC PI and IMC PID with their `τc` chosen so that their `Ms` is the
    /// final gains' own (so never more robust than the tuned gains): what
    /// the final gains' load IAE is set against. `None` for final gains
    /// without margins.
    pub rules_at_same_ms: Option<RulesAtMs>,
    /// Whether the final gains' load IAE is at or below the better of
    /// [`Self::rules_at_same_ms`]'s; `None` when neither rule reaches the
    /// `Ms`.
    pub load_iae_at_or_below_rules: Option<bool>,
    /// With a load weight (`suite --load`): the final gains' cost on the
    /// setpoint step alone against the step-only optimum under the same
    /// bound, `100 (step / step optimum − 1)`: what the load weight costs
    /// the step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_cost_over_step_optimum_pct: Option<f64>,
    /// Wall time of the training (s).
    pub wall_s: f64,
}

/// A process's line of the suite.
#[derive(Serialize, Clone, Debug)]
pub struct ProcessResult {
    /// Name.
    pub name: &'static str,
    /// Model.
    pub description: &'static str,
    /// The plant, as a loop file's `[plant]` gives it (what an independent
    /// scorer rebuilds: `scripts/check-suite`).
    pub plant: PlantSpec,
    /// Episode length of its loop.
    pub samples: u32,
    /// `Δt`.
    pub sample_time: f64,
    /// Baseline, AMIGO, SIMC PI (and for second-order plants the paper's
    /// rules), with MSE and margins.
    pub rules: Vec<(&'static str, ScoredGains)>,
    /// Tuned under `Ms ≤ 2`.
    pub constrained: Tuned,
    /// Tuned without an `Ms` bound (stability still required).
    pub unconstrained: Tuned,
    /// Wall time of the process (s).
    pub wall_s: f64,
    /// Step responses: baseline, tuned (constrained), tuned (free).
    #[serde(skip)]
    pub responses: [Vec<f32>; 3],
}

/// The suite.
#[derive(Serialize, Clone, Debug)]
pub struct SuiteReport {
    /// The tuner: `ddpg` or `safe-bo`.
    pub tuner: &'static str,
    /// Its preset.
    pub preset: String,
    /// Episodes per run.
    pub episodes: usize,
    /// Seed of every run.
    pub seed: u64,
    /// `[objective] load` of every run (`suite --load`), when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub load_weight: Option<f64>,
    /// Processes within 2 % of their optimum, constrained.
    pub within_2pct_constrained: usize,
    /// ... and unconstrained.
    pub within_2pct_unconstrained: usize,
    /// Sum over the constrained runs.
    pub implemented_unstable_exact_constrained: usize,
    /// Sum over the unconstrained runs.
    pub implemented_unstable_exact_unconstrained: usize,
    /// Constrained runs whose final load IAE is at or below the better of
    /// SIMC PI and IMC PID at the same `Ms`.
    pub load_at_or_below_rules_constrained: usize,
    /// ... and unconstrained.
    pub load_at_or_below_rules_unconstrained: usize,
    /// With a load weight: constrained runs whose final step cost is within
    /// 10 % of the step-only optimum under the same bound.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_cost_within_10pct_constrained: Option<usize>,
    /// Wall time of the whole suite (s).
    pub wall_s: f64,
    /// Every process.
    pub processes: Vec<ProcessResult>,
}

impl SuiteReport {
    /// The suite's result in one sentence, as stdout and SUITE.md both
    /// give it: runs within 2 % of their optimum, implemented gain sets
    /// with `ρ ≥ 1`, and final load IAEs at or below the rules' at the same
    /// `Ms`, with the `Ms` bound and without.
    pub fn headline(&self) -> String {
        let n = self.processes.len();
        let step_cost = self
            .step_cost_within_10pct_constrained
            .map_or(String::new(), |k| {
                format!("; step cost within 10 % of the step-only optimum: {k}/{n} with Ms ≤ 2")
            });
        format!(
            "within 2 % of the optimum {}/{n} with Ms ≤ 2, {}/{n} without; implemented ρ ≥ 1: {} with, {} without; load IAE ≤ the better of SIMC PI and IMC PID at the same Ms: {}/{n} with Ms ≤ 2, {}/{n} without{step_cost}",
            self.within_2pct_constrained,
            self.within_2pct_unconstrained,
            self.implemented_unstable_exact_constrained,
            self.implemented_unstable_exact_unconstrained,
            self.load_at_or_below_rules_constrained,
            self.load_at_or_below_rules_unconstrained
        )
    }
}

/// What every run of a suite shares: the tuner's preset, the episodes,
/// the seed.
#[derive(Clone, Copy, Debug)]
pub struct SuiteRuns<'a> {
    /// A preset of [`crate::config::PRESETS`]: `default` (DDPG) or `safe-bo`.
    pub preset: &'a str,
    /// Training episodes per run.
    pub episodes: usize,
    /// Seed of every run.
    pub seed: u64,
    /// `[objective] load` of every process (`suite --load`); `None`: the
    /// setpoint step alone.
    pub load: Option<f64>,
}

fn config_for(process: &Process, runs: SuiteRuns<'_>, max_ms: Option<f64>) -> Result<TrainConfig> {
    let (episodes, seed) = (runs.episodes, runs.seed);
    let mut config = TrainConfig::preset(runs.preset, Case::Two)?;
    config.episodes = episodes;
    config.seed = seed;
    config.plant = Some(process.plant.clone());
    config.control = LoopKeys {
        sample_time: Some(process.sample_time),
        setpoint: Some(1.0),
        u_limits: Some([-5.0, 5.0]),
        ..LoopKeys::default()
    };
    config.tuning = TuningKeys {
        max_ms: Some(max_ms.unwrap_or(f64::INFINITY)),
        ..TuningKeys::default()
    };
    config.objective.load = runs.load;
    Ok(config)
}

fn tune(process: &Process, runs: SuiteRuns<'_>, max_ms: Option<f64>) -> Result<(Tuned, Vec<f32>)> {
    let config = config_for(process, runs, max_ms)?;
    let definition = LoopFile::resolve(&config.loop_file(), Case::Two)
        .map_err(|e| Error::invalid(format!("{}: {e}", process.name)))?;
    let reference = Reference::new(&definition)?;
    let training = train_simulated(&config, &definition, |_| {})?;
    let summary = summarise(
        &config,
        &definition,
        &training,
        &reference,
        None,
        &runners::link::RunnerSpec::Simulated,
    );
    let mut sim = definition.evaluation().simulator()?;
    let response = sim.episode(training.final_gains).y;
    // The rules and the step-only optimum are scored on the step alone.
    let step = definition.step_only();
    let rules_at_same_ms = summary
        .final_
        .robustness
        .map(|r| rules_at_ms(&step, r.margins.max_sensitivity))
        .transpose()?;
    let step_cost_over_step_optimum_pct = match definition.objective {
        None => None,
        Some(_) => {
            let optimum = Reference::new(&step)?.optimum;
            let own = step
                .evaluation()
                .simulator()?
                .unsupervised_outcome(training.final_gains)
                .mse();
            Some(100.0 * (f64::from(own) / f64::from(optimum.mse) - 1.0))
        }
    };
    let load_iae_at_or_below_rules = match (
        summary.final_.load_iae,
        rules_at_same_ms.and_then(|r| r.best_load_iae()),
    ) {
        (Some(tuned), Some(rule)) => Some(tuned <= rule),
        _ => None,
    };
    Ok((
        Tuned {
            max_ms,
            final_: summary.final_,
            optimum: summary.optimum,
            gap_to_optimum_pct: summary.gap_to_optimum_pct,
            final_episode: training.final_episode.metrics,
            episodes_to_2pct: summary.episodes_to_2pct,
            switches: summary.switches,
            refused: summary.refused,
            implemented_unstable_exact: summary.implemented_unstable_exact,
            rules_at_same_ms,
            load_iae_at_or_below_rules,
            step_cost_over_step_optimum_pct,
            wall_s: summary.wall_s,
        },
        response,
    ))
}

fn run_process(process: &Process, runs: SuiteRuns<'_>) -> Result<ProcessResult> {
    let started = Instant::now();
    let config = config_for(process, runs, Some(loop_file::DEFAULT_MAX_MS))?;
    let definition = config
        .loop_definition()
        .map_err(|e| Error::invalid(format!("process {}: {e}", process.name)))?;
    let rules = rules(&definition)?
        .into_iter()
        .filter_map(|r| Some((r.name, r.scored?)))
        .collect();
    let mut sim = definition.evaluation().simulator()?;
    let baseline = sim.episode(definition.setup.baseline).y;
    let (constrained, tuned_robust) = tune(process, runs, Some(loop_file::DEFAULT_MAX_MS))?;
    let (unconstrained, tuned_free) = tune(process, runs, None)?;
    Ok(ProcessResult {
        name: process.name,
        description: process.description,
        plant: process.plant.clone(),
        samples: definition.setup.test.samples,
        sample_time: process.sample_time,
        rules,
        constrained,
        unconstrained,
        wall_s: started.elapsed().as_secs_f64(),
        responses: [baseline, tuned_robust, tuned_free],
    })
}

/// Runs `processes` (e.g. the [`batch`]) in parallel and writes `suite.json` and
/// `responses.png` into `out`, and the Markdown report to `report`.
///
/// # Errors
/// A process cannot be tuned, or a file written.
pub fn suite(
    processes: &[Process],
    runs: SuiteRuns<'_>,
    out: &Path,
    report_path: &Path,
    tick: impl Fn(&str) + Sync,
) -> Result<SuiteReport> {
    create_dir(out)?;
    let started = Instant::now();
    let processes: Vec<ProcessResult> = processes
        .par_iter()
        .map(|p| {
            let result = run_process(p, runs);
            tick(p.name);
            result
        })
        .collect::<Result<_>>()?;
    let within = |f: fn(&ProcessResult) -> &Tuned| {
        processes
            .iter()
            .filter(|p| f(p).gap_to_optimum_pct <= 2.0)
            .count()
    };
    let unstable = |f: fn(&ProcessResult) -> &Tuned| {
        processes
            .iter()
            .map(|p| f(p).implemented_unstable_exact)
            .sum()
    };
    let load_at_or_below = |f: fn(&ProcessResult) -> &Tuned| {
        processes
            .iter()
            .filter(|p| f(p).load_iae_at_or_below_rules == Some(true))
            .count()
    };
    let report = SuiteReport {
        tuner: TrainConfig::preset(runs.preset, Case::Two)?.tuner.name(),
        preset: runs.preset.to_string(),
        episodes: runs.episodes,
        seed: runs.seed,
        load_weight: runs.load,
        within_2pct_constrained: within(|p| &p.constrained),
        within_2pct_unconstrained: within(|p| &p.unconstrained),
        implemented_unstable_exact_constrained: unstable(|p| &p.constrained),
        implemented_unstable_exact_unconstrained: unstable(|p| &p.unconstrained),
        load_at_or_below_rules_constrained: load_at_or_below(|p| &p.constrained),
        load_at_or_below_rules_unconstrained: load_at_or_below(|p| &p.unconstrained),
        step_cost_within_10pct_constrained: runs.load.map(|_| {
            processes
                .iter()
                .filter(|p| {
                    p.constrained
                        .step_cost_over_step_optimum_pct
                        .is_some_and(|pct| pct <= 10.0)
                })
                .count()
        }),
        wall_s: started.elapsed().as_secs_f64(),
        processes,
    };
    write_file(
        &out.join("suite.json"),
        report::to_string(&report)?.as_bytes(),
    )?;
    // The figure and data as the report's reader finds them.
    let folder = report_path
        .parent()
        .and_then(|parent| out.strip_prefix(parent).ok())
        .unwrap_or(out);
    write_file(report_path, markdown(&report, folder).as_bytes())?;
    let panels: Vec<SuitePanel<'_>> = report
        .processes
        .iter()
        .map(|p| SuitePanel {
            title: format!("{}: {}", p.name, p.description),
            sample_time: p.sample_time,
            responses: &p.responses,
        })
        .collect();
    atomically(&out.join("responses.png"), |path| {
        Ok(suite_figure(
            path,
            "Step responses: derived baseline (grey), tuned with Ms ≤ 2 (blue), without an Ms bound (red)",
            &panels,
        )?)
    })?;
    Ok(report)
}

fn margins(m: Option<Robustness>) -> String {
    m.map_or("—".into(), |m| {
        format!(
            "{:.2} / {} / {}",
            m.margins.max_sensitivity,
            m.margins
                .gain_margin_db()
                .map_or("—".into(), |g| format!("{g:.1}")),
            m.margins
                .phase_margin_deg
                .map_or("—".into(), |p| format!("{p:.0}"))
        )
    })
}

/// `load IAE, noise gain` of a gain set, `—` where not computed.
fn all_day(g: &ScoredGains) -> String {
    match (g.load_iae, g.noise_gain) {
        (Some(load), Some(noise)) => format!("{load:.2}, {noise:.2}"),
        _ => "—".into(),
    }
}

/// `SIMC PI / IMC PID` load IAE at a run's final `Ms`, marked `(lower)`
/// when the better of them is below the tuned gains'.
fn rules_at(t: &Tuned) -> String {
    let Some(rules) = t.rules_at_same_ms else {
        return "—".into();
    };
    let iae = |r: Option<super::tradeoff::RuleAtMs>| {
        r.and_then(|r| r.swept.scored.load_iae)
            .map_or("—".into(), |v| format!("{v:.2}"))
    };
    let mark = match t.load_iae_at_or_below_rules {
        Some(true) => "",
        Some(false) => " (lower)",
        None => "",
    };
    format!("{} / {}{mark}", iae(rules.simc_pi), iae(rules.imc_pid))
}

fn gains(g: &ScoredGains) -> String {
    format!(
        "[{:.3}, {:.3}, {:.3}]",
        g.gains.kp(),
        g.gains.ti(),
        g.gains.td()
    )
}

/// The suite as the Markdown of `docs/results/SUITE.md`; `folder` is where the
/// figure and data are, relative to the report.
pub fn markdown(r: &SuiteReport, folder: &Path) -> String {
    let mut out = format!(
        "# The benchmark suite\n\n\
         Generated by `pidtune suite --tuner {} --episodes {} --seed {}{}` (Case 2, \
         each process tuned with `Ms ≤ 2` and without an `Ms` bound — stability still required; {:.1} s on 2 cores). Every \
         process has unit gain, a unit setpoint, `u ∈ [−5, 5]`, and the baseline, ranges, `R_bmk` \
         and episode length derived from it (docs/LOOP.md). Margins are `Ms / GM (dB) / PM (°)` \
         on the exact sampled loop.\n\n\
         **{}** (the optimum under each run's own settings; both kinds of run refuse gains that \
         are unstable on the model before they run).\n\n",
        r.tuner,
        r.episodes,
        r.seed,
        r.load_weight
            .map_or(String::new(), |w| format!(" --load {w}")),
        r.wall_s,
        // The sentence stdout prints, opening a paragraph here.
        {
            let headline = r.headline();
            let mut chars = headline.chars();
            chars.next().map_or(String::new(), |first| {
                first.to_uppercase().chain(chars).collect::<String>()
            })
        },
    );
    if let Some(w) = r.load_weight {
        out.push_str(&format!(
            "Every episode holds the setpoint step and then a load step (`[objective] load = {w}`, \
             docs/LOOP.md): the MSE columns are that episode's cost, the one the tuner and the \
             optimum minimise; the load IAE is the 10 % load step's.\n\n"
        ));
    }
    out.push_str(
        "| process | Δt, T | baseline MSE (margins) | AMIGO MSE | SIMC PI MSE | tuned, Ms ≤ 2: gains, MSE, gap, margins | optimum, Ms ≤ 2 | tuned, free: MSE, gap, margins | optimum, free | IAE, overshoot, settling (Ms ≤ 2) | load IAE, noise gain (Ms ≤ 2; SIMC PI) | SIMC PI / IMC PID load IAE at the tuned Ms (Ms ≤ 2) | step cost over the step-only optimum (Ms ≤ 2) | episodes to 2 %, switches, refused | ρ ≥ 1 implemented (Ms ≤ 2 / free) | wall |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---:|\n",
    );
    for p in &r.processes {
        let rule = |name: &str| {
            p.rules
                .iter()
                .find(|(n, _)| *n == name)
                .map_or("—".into(), |(_, s)| format!("{:.4}", s.mse))
        };
        let baseline = p
            .rules
            .iter()
            .find(|(n, _)| *n == "baseline")
            .map_or("—".into(), |(_, s)| {
                format!("{:.4} ({})", s.mse, margins(s.robustness))
            });
        let (c, f) = (&p.constrained, &p.unconstrained);
        out.push_str(&format!(
            "| {} — {} | {} s, {} | {} | {} | {} | {} {:.4}, {:.2} %, {} | {:.4} | {:.4}, {:.2} %, {} | {:.4} | {:.3}, {:.1} %, {} | {} ({}) | {} | {} | {}, {}, {} | {} / {} | {:.1} s |\n",
            p.name,
            p.description,
            p.sample_time,
            p.samples,
            baseline,
            rule("amigo"),
            rule("simc_pi"),
            gains(&c.final_),
            c.final_.mse,
            c.gap_to_optimum_pct,
            margins(c.final_.robustness),
            c.optimum.mse,
            f.final_.mse,
            f.gap_to_optimum_pct,
            margins(f.final_.robustness),
            f.optimum.mse,
            c.final_episode.iae,
            c.final_episode.overshoot_pct,
            c.final_episode.settling_time.map_or("—".into(), |t| format!("{t:.1} s")),
            all_day(&c.final_),
            p.rules
                .iter()
                .find(|(n, _)| *n == "simc_pi")
                .map_or("—".into(), |(_, s)| all_day(s)),
            rules_at(c),
            c.step_cost_over_step_optimum_pct
                .map_or("—".into(), |pct| format!("{pct:+.1} %")),
            c.episodes_to_2pct.map_or("—".into(), |e| e.to_string()),
            c.switches,
            c.refused,
            c.implemented_unstable_exact,
            f.implemented_unstable_exact,
            p.wall_s,
        ));
    }
    let at = |file: &str| {
        if folder.as_os_str().is_empty() {
            file.to_string()
        } else {
            format!("{}/{file}", folder.display())
        }
    };
    out.push_str(&format!(
        "\n![step responses]({})\n\nData: `{}`.\n",
        at("responses.png"),
        at("suite.json")
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_batch_builds_the_polynomials_it_names() {
        assert_eq!(lag_power(3), vec![1.0, 3.0, 3.0, 1.0]);
        let a = alpha_lags(0.5);
        assert_eq!(a.len(), 5);
        assert_eq!(a.last(), Some(&1.0));
        assert!((a[0] - 0.5f64 * 0.25 * 0.125).abs() < 1e-15);
        for p in batch() {
            p.plant.model().unwrap();
        }
    }
}
