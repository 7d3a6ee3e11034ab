//! Tuners side by side on one loop: every preset over the same seeds, the
//! same measure of each (the deployable gains after every episode, judged
//! on the noise-free model), `compare.json`, `compare.csv` and the figure
//! `tuners.png`.

use super::tune::{RunTarget, Stats, Summary, run_one};
use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::fs::{atomically, create_dir, write_file};
use crate::plot::palette;
use crate::plot::{TunerRuns, tuner_comparison};
use crate::report;
use loop_file::LoopDefinition;
use plotters::style::RGBColor;
use rayon::prelude::*;
use serde::Serialize;
use std::cell::RefCell;
use std::fmt::Write as _;
use std::path::Path;

/// One preset's runs over the seeds.
#[derive(Serialize, Clone, Debug)]
pub struct TunerResult {
    /// The preset.
    pub preset: String,
    /// Its tuner: `ddpg` or `safe-bo`.
    pub tuner: &'static str,
    /// Episodes per run.
    pub episodes: usize,
    /// `episodes_to_2pct` over the seeds that reach it.
    pub episodes_to_2pct: Stats,
    /// Seeds whose deployable gains are not within 2 % for good by the end.
    pub never_within_2pct: usize,
    /// Final gains' gap to the optimum (%).
    pub gap_to_optimum_pct: Stats,
    /// Seeds whose final gains are within 1 %, 2 % and 3 % of the optimum.
    pub within_pct: [usize; 3],
    /// Supervisor switches per run.
    pub switches: Stats,
    /// Refused proposals per run.
    pub refused: Stats,
    /// Episodes whose implemented gains had `ρ ≥ 1`, summed over the seeds.
    pub implemented_unstable_exact_total: usize,
    /// Median tuner computation of the last ten episodes of each run (ms).
    pub tuner_ms_last_10: Stats,
    /// Wall time per run (s).
    pub wall_s: Stats,
    /// Plant time per run (s): episodes × samples × `Δt`.
    pub plant_time_s: f64,
}

/// The comparison.
#[derive(Serialize, Debug)]
pub struct Comparison {
    /// The loop.
    pub description: String,
    /// 1 or 2.
    pub case: u8,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// MSE of the same-settings optimum.
    pub optimum_mse: f32,
    /// Each preset.
    pub tuners: Vec<TunerResult>,
}

/// A preset's summaries and per-seed deployable-cost curves.
type PresetRuns = (Vec<Summary>, Vec<Vec<f64>>);

/// Colours of the presets in the figure, in order.
const COLORS: [RGBColor; 4] = palette::SERIES;

fn result_of(config: &TrainConfig, runs: &[Summary]) -> TunerResult {
    let stats = |f: fn(&Summary) -> f64| Stats::of(runs.iter().map(f));
    let within = |pct: f64| runs.iter().filter(|r| r.gap_to_optimum_pct <= pct).count();
    TunerResult {
        preset: config.preset.clone(),
        tuner: config.tuner.name(),
        episodes: config.episodes,
        episodes_to_2pct: Stats::of(
            runs.iter()
                .filter_map(|r| r.episodes_to_2pct.map(|e| e as f64)),
        ),
        never_within_2pct: runs.iter().filter(|r| r.episodes_to_2pct.is_none()).count(),
        gap_to_optimum_pct: stats(|r| r.gap_to_optimum_pct),
        within_pct: [within(1.0), within(2.0), within(3.0)],
        switches: stats(|r| r.switches as f64),
        refused: stats(|r| r.refused as f64),
        implemented_unstable_exact_total: runs.iter().map(|r| r.implemented_unstable_exact).sum(),
        tuner_ms_last_10: stats(|r| r.tuner_ms.last_10_median),
        wall_s: stats(|r| r.wall_s),
        plant_time_s: Stats::of(runs.iter().map(|r| r.plant_time_s)).median,
    }
}

/// Runs every config of `configs` (one per preset, the same loop) for each
/// seed into `out/<preset>/seed-<n>`, then writes `compare.json`,
/// `compare.csv` (preset, seed, episode, deployable cost, gap) and
/// `tuners.png`.
///
/// # Errors
/// A run fails, or an output cannot be written.
pub fn compare(
    configs: &[TrainConfig],
    definition: &LoopDefinition,
    seeds: &[u64],
    out: &Path,
    tick: impl Fn() + Sync,
) -> Result<Comparison> {
    create_dir(out)?;
    let reference = crate::app::tune::reference(definition)?;
    let optimum = f64::from(reference.optimum.mse);
    let mut results: Vec<PresetRuns> = Vec::new();
    for config in configs {
        let runs: Vec<(Summary, Vec<f64>)> = seeds
            .par_iter()
            .map(|&seed| {
                let config = TrainConfig {
                    seed,
                    ..config.clone()
                };
                let dir = out.join(&config.preset).join(format!("seed-{seed}"));
                let costs = RefCell::new(Vec::with_capacity(config.episodes));
                let summary = run_one(
                    &config,
                    definition,
                    &dir,
                    &reference,
                    false,
                    &RunTarget::simulated(),
                    |row| {
                        costs.borrow_mut().push(f64::from(row.deploy_mse));
                    },
                )
                .map_err(|e| Error::invalid(format!("{} seed {seed}: {e}", config.preset)))?;
                tick();
                Ok((summary, costs.into_inner()))
            })
            .collect::<Result<_>>()?;
        results.push(runs.into_iter().unzip());
    }
    let mut csv = String::from("preset,seed,episode,deploy_mse,gap_pct\n");
    for (config, (_, curves)) in configs.iter().zip(&results) {
        for (seed, curve) in seeds.iter().zip(curves) {
            for (k, cost) in curve.iter().enumerate() {
                let gap = 100.0 * (cost / optimum - 1.0);
                let _ = writeln!(csv, "{},{seed},{k},{cost},{gap}", config.preset);
            }
        }
    }
    write_file(&out.join("compare.csv"), csv.as_bytes())?;
    let comparison = Comparison {
        description: definition.describe(),
        case: definition.case.number(),
        seeds: seeds.to_vec(),
        optimum_mse: reference.optimum.mse,
        tuners: configs
            .iter()
            .zip(&results)
            .map(|(config, (summaries, _))| result_of(config, summaries))
            .collect(),
    };
    write_file(
        &out.join("compare.json"),
        report::to_string(&comparison)?.as_bytes(),
    )?;
    let series: Vec<TunerRuns<'_>> = configs
        .iter()
        .zip(&results)
        .zip(COLORS.iter().cycle())
        .map(|((config, (_, curves)), &color)| TunerRuns {
            label: if config.preset == config.tuner.name() {
                config.preset.clone()
            } else {
                format!("{} ({})", config.preset, config.tuner.name())
            },
            runs: curves,
            color,
        })
        .collect();
    atomically(&out.join("tuners.png"), |path| {
        Ok(tuner_comparison(
            path,
            &format!(
                "Deployable gains after each episode, case {}",
                definition.case.number()
            ),
            &series,
            optimum,
        )?)
    })?;
    Ok(comparison)
}
