//! `pidtune tune`: train the stability-preserving DDPG tuner.

use super::{create_dir, parse_case, write};
use crate::config::{PRESETS, TrainConfig};
use crate::json::{self, ScoredGains};
use crate::plot::{
    Curve, GainSeries, MapFigure, Trace, gains_over_episodes, learning_curve, map_figure,
    response_figure,
};
use crate::table;
use crate::tuner::{EpisodeRow, Training, train};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use pid_core::{Gains, SupervisorSettings};
use plotters::style::RGBColor;
use rayon::prelude::*;
use serde::Serialize;
use sim::stability::StabilityMap;
use sim::{Case, Optimum, Simulator, refine_optimum};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// 1: (Kp, τI) with τD = 2τI/3, u ∈ [0, 100]; 2: (Kp, τI, τD), u ∈ [−20, 100].
    #[arg(long, value_parser = parse_case)]
    case: Option<Case>,
    /// Hyperparameter preset: default (the project's) or paper (Table 2).
    #[arg(long)]
    preset: Option<String>,
    /// Training episodes.
    #[arg(long)]
    episodes: Option<usize>,
    /// Seed of the run.
    #[arg(long)]
    seed: Option<u64>,
    /// Several seeds A..B (both included), in parallel, with their distribution.
    #[arg(long, value_parser = parse_seeds)]
    seeds: Option<(u64, u64)>,
    /// Run without the supervisor (the paper's green curves).
    #[arg(long)]
    no_supervisor: bool,
    /// TOML file overriding any key of the preset (see docs/TRAINING.md).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output directory (default runs/<unix time>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print summary.json on stdout instead of the human summary.
    #[arg(long)]
    json: bool,
}

fn parse_seeds(s: &str) -> Result<(u64, u64), String> {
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
fn config(args: &Args) -> Result<TrainConfig, String> {
    let preset = args.preset.as_deref().unwrap_or("default");
    if !PRESETS.contains(&preset) {
        return Err(format!(
            "unknown preset '{preset}': use one of {}",
            PRESETS.join(", ")
        ));
    }
    let case = args.case.unwrap_or(Case::Two);
    let mut config = match &args.config {
        Some(path) => TrainConfig::from_file(path, preset, case)?,
        None => TrainConfig::preset(preset, case)?,
    };
    if let Some(case) = args.case {
        config.case = case.number();
    }
    if args.preset.is_some() && args.config.is_some() && config.preset != preset {
        return Err(format!(
            "--preset {preset} disagrees with the config's preset '{}'",
            config.preset
        ));
    }
    if let Some(n) = args.episodes {
        config.episodes = n;
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if args.no_supervisor {
        config.supervised = false;
    }
    config.validate()?;
    Ok(config)
}

#[derive(Serialize, Clone)]
pub(crate) struct Summary {
    pub(crate) case: u8,
    pub(crate) preset: String,
    pub(crate) seed: u64,
    pub(crate) episodes: usize,
    pub(crate) supervised: bool,
    #[serde(rename = "final")]
    pub(crate) final_: ScoredGains,
    pub(crate) final_switched: bool,
    pub(crate) best: ScoredGains,
    pub(crate) optimum: ScoredGains,
    pub(crate) gap_to_optimum_pct: f64,
    pub(crate) switches: usize,
    pub(crate) implemented_unstable_heuristic: usize,
    pub(crate) implemented_unstable_exact: usize,
    /// Lowest episode reward on the paper's scale, −MSE.
    pub(crate) min_reward: f64,
    /// Lowest reward the agent learnt from (the preset's reward scale).
    pub(crate) min_agent_reward: f64,
    pub(crate) max_mse: f32,
    pub(crate) baseline_mse: f32,
    /// First episode from which the moving average (50) of the MSE stays within 2 % of the optimum.
    pub(crate) episodes_to_2pct: Option<usize>,
    pub(crate) wall_s: f64,
    pub(crate) config: TrainConfig,
}

#[derive(Serialize)]
struct Distribution {
    seeds: Vec<u64>,
    final_mse: Stats,
    gap_to_optimum_pct: Stats,
    switches: Stats,
    within_2pct_of_optimum: usize,
    implemented_unstable_heuristic_total: usize,
    implemented_unstable_exact_total: usize,
    wall_s: Stats,
    runs: Vec<Summary>,
}

#[derive(Serialize)]
pub(crate) struct Stats {
    pub(crate) median: f64,
    pub(crate) min: f64,
    pub(crate) max: f64,
}

impl Stats {
    pub(crate) fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let mut v: Vec<f64> = values.into_iter().collect();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n == 0 {
            f64::NAN
        } else if n % 2 == 1 {
            v[n / 2]
        } else {
            (v[n / 2 - 1] + v[n / 2]) / 2.0
        };
        Self {
            median,
            min: v.first().copied().unwrap_or(f64::NAN),
            max: v.last().copied().unwrap_or(f64::NAN),
        }
    }
}

pub fn run(args: &Args) -> Result<(), String> {
    let config = config(args)?;
    let case = config.case()?;
    let out = args.out.clone().unwrap_or_else(|| {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        PathBuf::from(format!("runs/{now}"))
    });
    create_dir(&out)?;
    let reference = Reference::new(&config, case)?;
    match args.seeds {
        None => {
            let progress = progress_bar(config.episodes as u64, "episodes");
            let summary = run_one(&config, &out, &reference, |_| progress.inc(1))?;
            progress.finish_and_clear();
            let text = json::to_string(&summary)?;
            if args.json {
                println!("{text}");
            } else {
                print_summary(&summary, &out);
            }
        }
        Some((first, last)) => {
            let seeds: Vec<u64> = (first..=last).collect();
            let progress = progress_bar(seeds.len() as u64, "seeds");
            let failures = Mutex::new(Vec::new());
            let mut runs: Vec<Summary> = seeds
                .par_iter()
                .filter_map(|&seed| {
                    let config = TrainConfig {
                        seed,
                        ..config.clone()
                    };
                    let result = run_one(
                        &config,
                        &out.join(format!("seed-{seed}")),
                        &reference,
                        |_| {},
                    );
                    progress.inc(1);
                    result
                        .map_err(|e| {
                            failures
                                .lock()
                                .map(|mut f| f.push(format!("seed {seed}: {e}")))
                        })
                        .ok()
                })
                .collect();
            progress.finish_and_clear();
            if let Some(e) = failures.lock().ok().and_then(|f| f.first().cloned()) {
                return Err(e);
            }
            runs.sort_by_key(|r| r.seed);
            let distribution = Distribution {
                seeds,
                final_mse: Stats::of(runs.iter().map(|r| f64::from(r.final_.mse))),
                gap_to_optimum_pct: Stats::of(runs.iter().map(|r| r.gap_to_optimum_pct)),
                switches: Stats::of(runs.iter().map(|r| r.switches as f64)),
                within_2pct_of_optimum: runs.iter().filter(|r| r.gap_to_optimum_pct <= 2.0).count(),
                implemented_unstable_heuristic_total: runs
                    .iter()
                    .map(|r| r.implemented_unstable_heuristic)
                    .sum(),
                implemented_unstable_exact_total: runs
                    .iter()
                    .map(|r| r.implemented_unstable_exact)
                    .sum(),
                wall_s: Stats::of(runs.iter().map(|r| r.wall_s)),
                runs,
            };
            let text = json::to_string(&distribution)?;
            write(&out.join("summary.json"), &text)?;
            if args.json {
                println!("{text}");
            } else {
                let d = &distribution;
                println!(
                    "{} seeds, case {}, preset {}: final MSE median {:.4} [{:.4}, {:.4}], gap to optimum median {:.2} % [{:.2}, {:.2}], within 2 %: {}/{}",
                    d.seeds.len(),
                    config.case,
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
                println!(
                    "switches median {:.0} [{:.0}, {:.0}]; implemented unstable: {} by the paper's rule, {} by ρ ≥ 1; wrote {}/summary.json",
                    d.switches.median,
                    d.switches.min,
                    d.switches.max,
                    d.implemented_unstable_heuristic_total,
                    d.implemented_unstable_exact_total,
                    out.display()
                );
            }
        }
    }
    Ok(())
}

pub(crate) fn progress_bar(len: u64, unit: &str) -> ProgressBar {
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

/// The stability map and the global optimum of the run's loop.
pub(crate) struct Reference {
    pub(crate) map: StabilityMap,
    pub(crate) optimum: Optimum,
}

impl Reference {
    pub(crate) fn new(config: &TrainConfig, case: Case) -> Result<Self, String> {
        let setup = sim::LoopSetup {
            supervised: false,
            ..config.loop_setup()?
        };
        let sim = Simulator::new(setup).map_err(|e| e.to_string())?;
        let map = StabilityMap::compute(&sim, case, 0.2);
        let best = map.summary().ok_or("empty stability map")?.grid_best;
        let optimum = refine_optimum(&sim, case, best.gains);
        Ok(Self { map, optimum })
    }
}

pub(crate) fn run_one(
    config: &TrainConfig,
    out: &Path,
    reference: &Reference,
    tick: impl Fn(&EpisodeRow),
) -> Result<Summary, String> {
    create_dir(out)?;
    let csv_path = out.join("episodes.csv");
    let mut csv =
        csv::Writer::from_path(&csv_path).map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let mut csv_error = None;
    let training = train(config, |row| {
        // Flushed row by row: an interrupted run leaves what it finished.
        if let Err(e) = csv
            .serialize(row)
            .and_then(|()| csv.flush().map_err(csv::Error::from))
        {
            csv_error.get_or_insert(e.to_string());
        }
        tick(row);
    })?;
    if let Some(e) = csv_error {
        return Err(format!("{}: {e}", csv_path.display()));
    }
    let summary = summarise(config, &training, reference);
    write(&out.join("summary.json"), &json::to_string(&summary)?)?;
    write_table(config, &training, out)?;
    write_figures(config, &training, reference, out)?;
    Ok(summary)
}

pub(crate) fn summarise(config: &TrainConfig, t: &Training, reference: &Reference) -> Summary {
    let optimum = reference.optimum;
    let mse: Vec<f64> = t.rows.iter().map(|r| f64::from(r.mse)).collect();
    let averaged = crate::plot::moving_average(&mse, 50);
    let limit = 1.02 * f64::from(optimum.mse);
    let episodes_to_2pct = averaged
        .iter()
        .rposition(|&m| m > limit)
        .map_or(Some(0), |last| {
            (last + 1 < averaged.len()).then_some(last + 1)
        });
    Summary {
        case: config.case,
        preset: config.preset.clone(),
        seed: config.seed,
        episodes: config.episodes,
        supervised: config.supervised,
        final_: ScoredGains::new(t.final_gains, t.final_mse),
        final_switched: t.final_episode.record.switched_at.is_some(),
        best: ScoredGains::new(t.best.0, t.best.1),
        optimum: ScoredGains::new(optimum.gains, optimum.mse),
        gap_to_optimum_pct: 100.0 * (f64::from(t.final_mse) / f64::from(optimum.mse) - 1.0),
        switches: t.rows.iter().filter(|r| r.switched).count(),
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
        episodes_to_2pct,
        wall_s: t.wall_s,
        config: config.clone(),
    }
}

pub(crate) fn write_table(config: &TrainConfig, t: &Training, out: &Path) -> Result<(), String> {
    let setup = config.loop_setup()?;
    let supervisor = SupervisorSettings {
        benchmark_mse: t.benchmark_mse,
        lambda: config.control.lambda,
        episode_len: config.control.samples,
    };
    let gains_table = table::single(
        setup.sample_time as f32,
        setup.limits,
        config.param_ranges(),
        setup.baseline,
        supervisor,
        config.plant.gain as f32,
        t.final_gains,
    )
    .map_err(|e| format!("gain table: {e}"))?;
    let bytes = table::encode(&gains_table).map_err(|e| format!("gain table: {e}"))?;
    std::fs::write(out.join("gains.bin"), bytes).map_err(|e| format!("gains.bin: {e}"))?;
    write(
        &out.join("gains.rs"),
        &table::to_rust(&gains_table).map_err(|e| e.to_string())?,
    )?;
    write(
        &out.join("gains.h"),
        &table::to_c(&gains_table).map_err(|e| e.to_string())?,
    )?;
    Ok(())
}

fn as_array(g: Gains) -> [f32; 3] {
    [g.kp(), g.ti(), g.td()]
}

pub(crate) fn write_figures(
    config: &TrainConfig,
    t: &Training,
    reference: &Reference,
    out: &Path,
) -> Result<(), String> {
    let case = config.case()?;
    let label = if config.supervised {
        "with supervisor"
    } else {
        "without supervisor"
    };
    let rewards: Vec<f64> = t.rows.iter().map(|r| -f64::from(r.mse)).collect();
    learning_curve(
        &out.join("learning_curve.png"),
        &format!(
            "Learning curve, case {}, preset {}, seed {} ({label})",
            config.case, config.preset, config.seed
        ),
        "episode reward −MSE",
        &[Curve {
            label: label.into(),
            rewards: &rewards,
            color: RGBColor(214, 39, 40),
        }],
        50,
    )?;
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
    gains_over_episodes(
        &out.join("gains.png"),
        &format!(
            "Explored and implemented gains, case {}, seed {}",
            config.case, config.seed
        ),
        &GainSeries {
            explored: &explored,
            implemented: &implemented,
            optimum: as_array(reference.optimum.gains),
        },
    )?;
    let cloud = |v: &[[f32; 3]]| -> Vec<Gains> {
        v.iter()
            .filter_map(|g| Gains::new(g[0], g[1], g[2]).ok())
            .collect()
    };
    map_figure(
        &out.join("map.png"),
        &MapFigure {
            title: format!(
                "Explored (green) and implemented (purple) gains over the case {} stability map",
                config.case
            ),
            case,
            step: 0.2,
            points: &reference.map.points,
            markers: vec![
                (
                    format!("global optimum, MSE {:.3}", reference.optimum.mse),
                    reference.optimum.gains,
                    RGBColor(0, 0, 0),
                ),
                (
                    format!("final gains, MSE {:.3}", t.final_mse),
                    t.final_gains,
                    RGBColor(31, 119, 180),
                ),
            ],
            clouds: vec![
                ("explored".into(), cloud(&explored), RGBColor(44, 160, 44)),
                (
                    "implemented".into(),
                    cloud(&implemented),
                    RGBColor(148, 103, 189),
                ),
            ],
        },
    )?;
    let worst = &t.worst_episode;
    let last = &t.last_episode;
    let mut marks = Vec::new();
    if let Some(n) = worst.record.switched_at {
        marks.push((n as usize, RGBColor(214, 39, 40)));
    }
    response_figure(
        &out.join("episodes.png"),
        &format!(
            "Worst (MSE {:.2}) and last (MSE {:.2}) training episodes",
            worst.metrics.mse, last.metrics.mse
        ),
        &[
            Trace {
                label: "worst episode".into(),
                y: &worst.y,
                u: &worst.u,
                color: RGBColor(214, 39, 40),
            },
            Trace {
                label: "last episode".into(),
                y: &last.y,
                u: &last.u,
                color: RGBColor(31, 119, 180),
            },
        ],
        worst.setpoint,
        worst.sample_time,
        &marks,
    )
}

fn print_summary(s: &Summary, out: &Path) {
    println!(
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
    println!(
        "final gains Kp {:.3} τI {:.3} τD {:.3}: MSE {:.4}, {:.2} % from the optimum MSE {:.4} (Kp {:.3} τI {:.3} τD {:.3})",
        s.final_.kp,
        s.final_.ti,
        s.final_.td,
        s.final_.mse,
        s.gap_to_optimum_pct,
        s.optimum.mse,
        s.optimum.kp,
        s.optimum.ti,
        s.optimum.td
    );
    println!(
        "switches {}, implemented gains unstable: {} by the paper's rule, {} by ρ ≥ 1; lowest reward (−MSE) {:.2}",
        s.switches, s.implemented_unstable_heuristic, s.implemented_unstable_exact, s.min_reward
    );
    println!(
        "wrote {}: episodes.csv summary.json gains.bin gains.rs gains.h and figures",
        out.display()
    );
}
