//! `pidtune reproduce`: every experiment of the paper's Section 4 on the
//! default plant (SEMANTICS §8), the figures and data behind them, and the
//! claims table of `docs/results/REPRODUCTION.md`.

pub mod adaptivity;
mod report;

use crate::app::switch_rule_audit::audit;
use crate::app::tune::{Stats, Summary, summarise, train_simulated, write_figures};
use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::fs::{atomically, create_dir, write_file};
use crate::plot::palette::{self, BLUE, GREEN, GREY, ORANGE, PURPLE, RED};
use crate::plot::{
    Curve, MapFigure, Trace, bar_chart, learning_curve, map_figure, response_figure,
};
use crate::session::Training;
use loop_file::LoopDefinition;
use loop_file::Reference;
use pid_core::Gains;
use rayon::prelude::*;
use serde::Serialize;
use sim::paper::PAPER_SAMPLE_TIME;
use sim::{Case, Simulator, Sopdt, StepTest, classical_rules};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to run.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Directory of figures and data.
    pub out: PathBuf,
    /// The Markdown report.
    pub report: PathBuf,
    /// Seeds `1..=seeds`.
    pub seeds: u64,
    /// Training episodes per run (the paper: 2000); the gain ramp takes
    /// half as many, the hold after it a quarter.
    pub episodes: usize,
}

/// One experiment's runs over all seeds.
struct Runs {
    summaries: Vec<Summary>,
    trainings: Vec<Training>,
    /// What its `summary.json` leaves out: the wall times.
    timing: serde_json::Value,
}

/// The file beside the results that holds what changes from one run to
/// the next with the same numbers — wall times, the commit — so that a
/// rerun leaves the tracked results as they were (not tracked itself). In
/// a folder of its own: the record of the files written beside it
/// ([`crate::fs::RECORD`]) names each with its hash, so the record of its
/// folder changes with it.
pub const TIMING: &str = "timing/timing.json";

/// The folders of one training experiment: each holds [`RUN_OUTPUTS`].
const RUN_FOLDERS: [&str; 3] = ["case1", "case2-supervised", "case2-unsupervised"];

/// What each of [`RUN_FOLDERS`] holds: a summary, the first seed's
/// episodes and `tune`'s figures of it.
const RUN_OUTPUTS: [&str; 6] = [
    "summary.json",
    "episodes-seed1.csv",
    "learning_curve.png",
    "gains.png",
    "map.png",
    "episodes.png",
];

/// The rest of what `reproduce` writes into its directory.
const OTHER_OUTPUTS: [&str; 15] = [
    TIMING,
    "case2/learning_curves.png",
    "case2/implemented_map.png",
    "case2/worst_episodes.png",
    "case2/last_episodes.png",
    "rules/responses.png",
    "rules/mse.png",
    "rules/rules.json",
    "adaptivity/adaptivity-seed1.csv",
    "adaptivity/rewards.png",
    "adaptivity/rewards_zoom.png",
    "adaptivity/final_responses.png",
    "adaptivity/evolution.png",
    "adaptivity/adaptivity.json",
    "rule-audit/rule_audit.json",
];

/// Every file [`reproduce`] writes, the report last: what is checked
/// before it starts (none may hold a file pidtune did not write).
pub fn outputs(settings: &Settings) -> Vec<PathBuf> {
    RUN_FOLDERS
        .iter()
        .flat_map(|folder| {
            RUN_OUTPUTS
                .iter()
                .map(move |file| Path::new(folder).join(file))
        })
        .chain(OTHER_OUTPUTS.iter().map(PathBuf::from))
        .map(|relative| settings.out.join(relative))
        .chain(std::iter::once(settings.report.clone()))
        .collect()
}

/// Keys of a summary that are the machine's, not the method's.
const TIMING_KEYS: [&str; 2] = ["wall_s", "tuner_ms"];

/// Removes every [`TIMING_KEYS`] entry from `value`, at any depth, and
/// returns them in the same shape (empty objects where there were none).
fn split_timing(value: &mut serde_json::Value) -> serde_json::Value {
    use serde_json::Value;
    let empty = |v: &Value| matches!(v, Value::Object(m) if m.is_empty());
    match value {
        Value::Object(map) => {
            let mut timing = serde_json::Map::new();
            for key in TIMING_KEYS {
                // `shift_remove` keeps the other keys in their order.
                if let Some(v) = map.shift_remove(key) {
                    timing.insert(key.to_string(), v);
                }
            }
            for (key, inner) in map.iter_mut() {
                let t = split_timing(inner);
                if !empty(&t) {
                    timing.insert(key.clone(), t);
                }
            }
            Value::Object(timing)
        }
        Value::Array(items) => {
            let all: Vec<Value> = items.iter_mut().map(split_timing).collect();
            if all.iter().all(empty) {
                Value::Object(serde_json::Map::new())
            } else {
                Value::Array(all)
            }
        }
        _ => Value::Object(serde_json::Map::new()),
    }
}

#[derive(Serialize)]
struct RunsJson<'a> {
    wall_s: f64,
    final_mse: Stats,
    gap_to_optimum_pct: Stats,
    min_reward: Stats,
    switches: Stats,
    runs: &'a [Summary],
}

/// The preset every experiment trains with.
pub const PRESET: &str = "model-free";

fn config(case: Case, supervised: bool, episodes: usize) -> Result<(TrainConfig, LoopDefinition)> {
    let mut c = TrainConfig::preset(PRESET, case)?;
    c.episodes = episodes;
    c.supervisor.enabled = Some(supervised);
    let definition = c.loop_definition()?;
    Ok((c, definition))
}

fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<()> {
    let fail = |e: csv::Error| Error::Csv {
        path: path.to_path_buf(),
        source: e,
    };
    atomically(path, |temporary| {
        let mut csv = csv::Writer::from_path(temporary).map_err(fail)?;
        for row in rows {
            csv.serialize(row).map_err(fail)?;
        }
        csv.flush().map_err(|e| fail(e.into()))
    })
}

fn run_seeds(
    (config, definition): &(TrainConfig, LoopDefinition),
    seeds: u64,
    reference: &Reference,
    dir: &Path,
) -> Result<Runs> {
    let started = Instant::now();
    let trainings: Vec<Training> = (1..=seeds)
        .into_par_iter()
        .map(|seed| {
            train_simulated(
                &TrainConfig {
                    seed,
                    ..config.clone()
                },
                definition,
                |_| {},
            )
        })
        .collect::<Result<_>>()?;
    let wall_s = started.elapsed().as_secs_f64();
    let summaries: Vec<Summary> = trainings
        .iter()
        .zip(1..)
        .map(|(t, seed)| {
            summarise(
                &TrainConfig {
                    seed,
                    ..config.clone()
                },
                definition,
                t,
                reference,
                None,
                &runners::link::RunnerSpec::Simulated,
            )
        })
        .collect();
    create_dir(dir)?;
    let stats = |f: fn(&Summary) -> f64| Stats::of(summaries.iter().map(f));
    let data = RunsJson {
        wall_s,
        final_mse: stats(|s| f64::from(s.final_.mse)),
        gap_to_optimum_pct: stats(|s| s.gap_to_optimum_pct),
        min_reward: stats(|s| s.min_reward),
        switches: stats(|s| s.switches as f64),
        runs: &summaries,
    };
    // Through the text, not `to_value`: an f32 keeps its shortest digits
    // (4.56, not 4.559999942779541).
    let mut value: serde_json::Value = serde_json::from_str(&crate::report::to_string(&data)?)?;
    let timing = split_timing(&mut value);
    write_file(
        &dir.join("summary.json"),
        crate::report::to_string(&value)?.as_bytes(),
    )?;
    let first = trainings.first().ok_or_else(no_seed)?;
    write_csv(&dir.join("episodes-seed1.csv"), &first.rows)?;
    write_figures(
        &TrainConfig {
            seed: 1,
            ..config.clone()
        },
        definition,
        first,
        reference,
        dir,
    )?;
    Ok(Runs {
        summaries,
        trainings,
        timing,
    })
}

fn implemented(t: &Training) -> Vec<Gains> {
    t.rows
        .iter()
        .filter_map(|r| Gains::new(r.implemented_kp, r.implemented_ti, r.implemented_td).ok())
        .collect()
}

/// A figure of step responses of the paper's loop (its setpoint and
/// sample time, no switch marked), written atomically.
fn paper_step_figure(path: &Path, title: &str, traces: &[Trace<'_>]) -> Result<()> {
    atomically(path, |temporary| {
        Ok(response_figure(
            temporary,
            title,
            traces,
            Some(StepTest::PAPER.setpoint),
            PAPER_SAMPLE_TIME,
            &[],
        )?)
    })
}

fn no_seed() -> Error {
    Error::invalid("no seed ran")
}

/// Runs everything and writes the report.
///
/// # Errors
/// A run or a write failed.
pub fn reproduce(settings: &Settings, progress: impl Fn(&str)) -> Result<()> {
    // Before the outputs are rewritten: they are tracked files themselves.
    let commit = report::commit();
    let out = &settings.out;
    create_dir(out)?;
    let n = settings.seeds;
    let episodes = settings.episodes;

    progress(&format!(
        "case 1: {n} seeds × {episodes} episodes, supervisor on"
    ));
    let case1_config = config(Case::One, true, episodes)?;
    let reference1 = Reference::new(&case1_config.1)?;
    let case1 = run_seeds(&case1_config, n, &reference1, &out.join("case1"))?;

    progress(&format!(
        "case 2: {n} seeds × {episodes} episodes, with and without the supervisor"
    ));
    let sup_config = config(Case::Two, true, episodes)?;
    let free_config = config(Case::Two, false, episodes)?;
    let reference2 = Reference::new(&sup_config.1)?;
    let supervised = run_seeds(&sup_config, n, &reference2, &out.join("case2-supervised"))?;
    let free = run_seeds(
        &free_config,
        n,
        &reference2,
        &out.join("case2-unsupervised"),
    )?;
    case2_figures(&out.join("case2"), &supervised, &free, &reference2)?;

    progress("comparison with the classical tuning rules");
    let started = Instant::now();
    let rules = compare_rules(&out.join("rules"), &supervised)?;
    let rules_wall = started.elapsed().as_secs_f64();

    progress(&format!(
        "adaptivity: {n} seeds, plant gain 0.3 → 0.5 over {} episodes, then {} held",
        episodes / 2,
        episodes / 4
    ));
    let started = Instant::now();
    let adaptations: Vec<adaptivity::Adaptation> = (1..=n)
        .into_par_iter()
        .map(|seed| {
            adaptivity::run(
                &TrainConfig {
                    seed,
                    ..sup_config.0.clone()
                },
                &sup_config.1,
                episodes / 2,
                episodes / 4,
            )
        })
        .collect::<Result<_>>()?;
    let adapt_wall = started.elapsed().as_secs_f64();
    adaptivity_outputs(&out.join("adaptivity"), &adaptations)?;

    progress("supervisor rules on every grid gain set of both cases");
    let started = Instant::now();
    let mut rule_audits = Vec::new();
    for (definition, reference) in [(&case1_config.1, &reference1), (&sup_config.1, &reference2)] {
        for rule in sim::SwitchRule::ALL {
            let mut under = definition.clone();
            under.setup.rule = rule;
            rule_audits.push((definition.case.number(), audit(&under, &reference.map)?));
        }
    }
    let rule_audit_wall = started.elapsed().as_secs_f64();
    let audit_dir = out.join("rule-audit");
    create_dir(&audit_dir)?;
    write_file(
        &audit_dir.join("rule_audit.json"),
        crate::report::to_string(&rule_audits)?.as_bytes(),
    )?;

    progress("report");
    let timing = serde_json::json!({
        "commit": commit,
        "case1": case1.timing,
        "case2-supervised": supervised.timing,
        "case2-unsupervised": free.timing,
        "rules_wall_s": rules_wall,
        "adaptivity_wall_s": adapt_wall,
        "rule_audit_wall_s": rule_audit_wall,
    });
    create_dir(out.join(TIMING).parent().unwrap_or(out))?;
    write_file(
        &out.join(TIMING),
        crate::report::to_string(&timing)?.as_bytes(),
    )?;
    let report = report::Report {
        settings,
        case1: report::Experiment {
            summaries: &case1.summaries,
        },
        supervised: report::Experiment {
            summaries: &supervised.summaries,
        },
        free: report::Experiment {
            summaries: &free.summaries,
        },
        rules: &rules,
        adaptations: &adaptations,
        optimum1: reference1.optimum,
        optimum2: reference2.optimum,
        rule_audits: &rule_audits,
    };
    write_file(&settings.report, report.markdown().as_bytes())
}

fn case2_figures(dir: &Path, supervised: &Runs, free: &Runs, reference: &Reference) -> Result<()> {
    create_dir(dir)?;
    let (s, f) = match (supervised.trainings.first(), free.trainings.first()) {
        (Some(s), Some(f)) => (s, f),
        _ => return Err(no_seed()),
    };
    let rewards = |t: &Training| -> Vec<f64> { t.rows.iter().map(|r| -f64::from(r.mse)).collect() };
    let (rs, rf) = (rewards(s), rewards(f));
    atomically(&dir.join("learning_curves.png"), |path| {
        Ok(learning_curve(
            path,
            "Case 2 learning curves, seed 1: with (red) and without (green) the supervisor",
            "episode reward −MSE",
            &[
                Curve {
                    label: "without supervisor".into(),
                    rewards: &rf,
                    color: GREEN,
                },
                Curve {
                    label: "with supervisor".into(),
                    rewards: &rs,
                    color: RED,
                },
            ],
            50,
        )?)
    })?;
    atomically(&dir.join("implemented_map.png"), |path| {
        Ok(map_figure(
        path,
        &MapFigure {
            title:
                "Case 2, seed 1: implemented gains with (purple) and without (green) the supervisor"
                    .into(),
            case: Case::Two,
            grid: reference.map.grid,
            heuristic_threshold: reference.map.threshold,
            points: &reference.map.points,
            markers: vec![(
                format!("global optimum, MSE {:.3}", reference.optimum.mse),
                reference.optimum.gains,
                palette::BLACK,
            )],
            clouds: vec![
                (
                    "implemented, without supervisor".into(),
                    implemented(f),
                    GREEN,
                ),
                (
                    "implemented, with supervisor".into(),
                    implemented(s),
                    PURPLE,
                ),
            ],
        },
    )?)
    })?;
    let pair = |a: &sim::Episode, b: &sim::Episode, path: &Path, what: &str| {
        let mut marks = Vec::new();
        if let Some(n) = a.record.switched_at {
            marks.push((n as usize, RED));
        }
        atomically(path, |temporary| {
            Ok(response_figure(
                temporary,
                &format!(
                    "Case 2 {what} episodes, seed 1 (MSE {:.2} with, {:.2} without the supervisor)",
                    a.metrics.mse, b.metrics.mse
                ),
                &[
                    Trace {
                        label: "with supervisor".into(),
                        y: &a.y,
                        u: &a.u,
                        color: RED,
                    },
                    Trace {
                        label: "without supervisor".into(),
                        y: &b.y,
                        u: &b.u,
                        color: GREEN,
                    },
                ],
                Some(a.setpoint),
                a.sample_time,
                &marks,
            )?)
        })
    };
    pair(
        &s.worst_episode,
        &f.worst_episode,
        &dir.join("worst_episodes.png"),
        "worst",
    )?;
    pair(
        &s.last_episode,
        &f.last_episode,
        &dir.join("last_episodes.png"),
        "last",
    )
}

/// MSE of the rules and of each seed's learned gains, Case 2 limits, no supervisor.
#[derive(Serialize)]
struct RulesJson {
    rules: Vec<(String, [f32; 3], f32)>,
    learned: Vec<(u64, [f32; 3], f32)>,
}

/// The rules' MSE (IMC-PID, IMC-MAC, closed-loop specified), and per seed
/// whether the learned gains beat all three.
pub(crate) struct RulesComparison {
    pub(crate) rules: Vec<(String, f32)>,
    pub(crate) learned: Vec<f32>,
}

fn compare_rules(dir: &Path, supervised: &Runs) -> Result<RulesComparison> {
    create_dir(dir)?;
    let setup = sim::LoopSetup {
        supervised: false,
        ..sim::LoopSetup::paper(Case::Two)
    };
    let mut sim = Simulator::new(setup)?;
    let all = classical_rules(&Sopdt::PAPER)?;
    let paper_rules: Vec<(&str, Gains)> = all
        .into_iter()
        .filter(|(name, _)| ["imc_pid", "imc_mac", "closed_loop_specified"].contains(name))
        .collect();
    let learned: Vec<f32> = supervised.trainings.iter().map(|t| t.final_mse).collect();
    let rl = supervised
        .trainings
        .first()
        .ok_or_else(no_seed)?
        .final_gains;
    let rl_episode = sim.episode(rl);
    let episodes: Vec<(String, sim::Episode)> = paper_rules
        .iter()
        .map(|(name, g)| ((*name).to_string(), sim.episode(*g)))
        .collect();
    let colors = [ORANGE, GREEN, GREY];
    let mut traces = vec![Trace {
        label: format!("RL, seed 1 (MSE {:.3})", rl_episode.metrics.mse),
        y: &rl_episode.y,
        u: &rl_episode.u,
        color: RED,
    }];
    for ((name, e), color) in episodes.iter().zip(colors) {
        traces.push(Trace {
            label: format!("{name} (MSE {:.3})", e.metrics.mse),
            y: &e.y,
            u: &e.u,
            color,
        });
    }
    paper_step_figure(
        &dir.join("responses.png"),
        "Step responses: RL-tuned PID against classical rules (case 2 limits)",
        &traces,
    )?;
    let mut bars = vec![(
        "RL (seed 1)".to_string(),
        f64::from(rl_episode.metrics.mse),
        RED,
    )];
    for ((name, e), color) in episodes.iter().zip(colors) {
        bars.push((name.clone(), f64::from(e.metrics.mse), color));
    }
    atomically(&dir.join("mse.png"), |path| {
        Ok(bar_chart(
            path,
            "Tracking MSE of the step test",
            "MSE",
            &bars,
        )?)
    })?;
    let rules: Vec<(String, f32)> = episodes
        .iter()
        .map(|(n, e)| (n.clone(), e.metrics.mse))
        .collect();
    let data = RulesJson {
        rules: paper_rules
            .iter()
            .zip(&rules)
            .map(|((n, g), (_, mse))| ((*n).to_string(), [g.kp(), g.ti(), g.td()], *mse))
            .collect(),
        learned: supervised
            .trainings
            .iter()
            .zip(1..)
            .map(|(t, seed)| {
                (
                    seed,
                    [t.final_gains.kp(), t.final_gains.ti(), t.final_gains.td()],
                    t.final_mse,
                )
            })
            .collect(),
    };
    write_file(
        &dir.join("rules.json"),
        crate::report::to_string(&data)?.as_bytes(),
    )?;
    Ok(RulesComparison { rules, learned })
}

fn adaptivity_outputs(dir: &Path, adaptations: &[adaptivity::Adaptation]) -> Result<()> {
    create_dir(dir)?;
    let first = adaptations.first().ok_or_else(no_seed)?;
    write_csv(&dir.join("adaptivity-seed1.csv"), &first.rows)?;
    let series = |f: fn(&adaptivity::AdaptRow) -> f32| -> Vec<f64> {
        first.rows.iter().map(|r| -f64::from(f(r))).collect()
    };
    let (agent, scheduled, baseline) = (
        series(|r| r.agent_mse),
        series(|r| r.scheduled_mse),
        series(|r| r.baseline_mse),
    );
    let start = first.rows.first().map_or(0, |r| r.episode);
    let scheduled_curve = Curve {
        label: "gain-scheduled PID".into(),
        rewards: &scheduled,
        color: ORANGE,
    };
    let agent_curve = Curve {
        label: "RL agent, learning".into(),
        rewards: &agent,
        color: BLUE,
    };
    let baseline_curve = Curve {
        label: "fixed baseline".into(),
        rewards: &baseline,
        color: GREEN,
    };
    atomically(&dir.join("rewards.png"), |path| {
        Ok(learning_curve(
            path,
            &format!(
                "Adaptivity, seed 1: plant gain ramps 0.3 → 0.5 from episode {start} (x: episodes after training)"
            ),
            "episode reward −MSE",
            &[baseline_curve, scheduled_curve.clone(), agent_curve.clone()],
            50,
        )?)
    })?;
    atomically(&dir.join("rewards_zoom.png"), |path| {
        Ok(learning_curve(
            path,
            "Adaptivity, seed 1: the agent against gain scheduling (x: episodes after training)",
            "episode reward −MSE",
            &[scheduled_curve, agent_curve],
            50,
        )?)
    })?;
    let [(ga, ma, ya, ua), (gs, ms, ys, us), (gb, mb, yb, ub)] = &first.final_responses;
    let label = |name: &str, g: &Gains, m: f32| {
        format!(
            "{name} [{:.2}, {:.2}, {:.2}] MSE {m:.3}",
            g.kp(),
            g.ti(),
            g.td()
        )
    };
    paper_step_figure(
        &dir.join("final_responses.png"),
        "Final responses at plant gain 0.5, seed 1",
        &[
            Trace {
                label: label("RL", ga, *ma),
                y: ya,
                u: ua,
                color: BLUE,
            },
            Trace {
                label: label("gain scheduled", gs, *ms),
                y: ys,
                u: us,
                color: ORANGE,
            },
            Trace {
                label: label("baseline", gb, *mb),
                y: yb,
                u: ub,
                color: GREEN,
            },
        ],
    )?;
    let colors = [GREY, PURPLE, RED, BLUE];
    let traces: Vec<Trace<'_>> = first
        .snapshots
        .iter()
        .zip(colors)
        .map(|(s, color)| Trace {
            label: format!("episode {} (K = {:.2})", s.episode, s.plant_gain),
            y: &s.y,
            u: &[],
            color,
        })
        .collect();
    paper_step_figure(
        &dir.join("evolution.png"),
        "The agent's (deterministic) responses as the plant changes, seed 1",
        &traces,
    )?;
    #[derive(Serialize)]
    struct SeedJson {
        seed: usize,
        agent_final_mse: f32,
        scheduled_final_mse: f32,
        baseline_final_mse: f32,
        agent_gains: [f32; 3],
    }
    let data: Vec<SeedJson> = adaptations
        .iter()
        .enumerate()
        .map(|(i, a)| SeedJson {
            seed: i + 1,
            agent_final_mse: a.final_responses[0].1,
            scheduled_final_mse: a.final_responses[1].1,
            baseline_final_mse: a.final_responses[2].1,
            agent_gains: [
                a.final_responses[0].0.kp(),
                a.final_responses[0].0.ti(),
                a.final_responses[0].0.td(),
            ],
        })
        .collect();
    write_file(
        &dir.join("adaptivity.json"),
        crate::report::to_string(&data)?.as_bytes(),
    )
}
