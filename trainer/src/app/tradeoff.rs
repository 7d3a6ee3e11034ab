//! `pidtune tradeoff`: what robustness costs. For each bound on the maximum
//! sensitivity `Ms` of a sweep, the constrained optimum of the loop's step
//! cost, and beside it SIMC PI and IMC PID with their closed-loop time
//! constant `τc` chosen to reach the same `Ms`: their step cost, load-step
//! IAE, margins, overshoot and noise gain, so an engineer sees what tuning
//! buys over the rules at equal robustness (issue "Tune for what the loop
//! does all day", item 3).

use crate::error::{Error, Result};
use crate::fs::{atomically, write_file};
use crate::plot::{TradeoffFigure, TradeoffSeries, tradeoff_figure};
use crate::report::{self, ScoredGains};
use loop_file::LoopDefinition;
use pid_core::Gains;
use serde::Serialize;
use sim::stability::{ClosedLoop, Robustness, StabilityMap};
use sim::{Reduction, refine_optimum_from};
use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

/// The default sweep of `Ms` bounds: from a very robust loop (1.2) to one
/// past the usual upper limit of 2.
pub const DEFAULT_SWEEP: [f64; 7] = [1.2, 1.4, 1.6, 1.8, 2.0, 2.2, 2.4];

/// Grid points the optimum under each bound is refined from.
const STARTS: usize = 5;

/// Bisection steps of a rule's `τc` (on `ln τc`): far below any `Ms` the
/// margins resolve.
const BISECTIONS: usize = 40;

/// A gain set of the sweep: its scores, and its step's overshoot.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SweptGains {
    /// Gains, step MSE, margins, load IAE, noise gain.
    #[serde(flatten)]
    pub scored: ScoredGains,
    /// The setpoint step's overshoot (% of the step).
    pub overshoot_pct: f64,
}

/// A rule with its `τc` chosen for an `Ms`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RuleAtMs {
    /// The closed-loop time constant that gives the bound's `Ms` (s).
    pub tau_c: f64,
    /// Its gains and their scores.
    #[serde(flatten)]
    pub swept: SweptGains,
}

/// One bound of the sweep, at one load weight.
#[derive(Clone, Debug, Serialize)]
pub struct TradeoffPoint {
    /// The `[objective] load` weight the optimum minimised (0: the step
    /// alone).
    pub load_weight: f64,
    /// The bound on `Ms`.
    pub max_ms: f64,
    /// The constrained optimum of the loop's episode cost within its
    /// ranges, scored on the step alone and the 10 % load step; `None` when
    /// no grid point meets the bound.
    pub tuned: Option<SweptGains>,
    /// The episode cost it minimised (the MSE of the step and, with a load
    /// weight, the load step after it: docs/LOOP.md, `[objective]`).
    pub objective_cost: Option<f32>,
    /// SIMC PI at the same `Ms`; `None` when no `τc` reaches it.
    pub simc_pi: Option<RuleAtMs>,
    /// IMC PID at the same `Ms` (first-order reductions only).
    pub imc_pid: Option<RuleAtMs>,
    /// How much lower the tuned step cost is than the better rule's (%;
    /// negative: higher).
    pub gain_over_rules_pct: Option<f64>,
    /// How much lower the tuned load-step IAE is than the better rule's (%).
    pub load_gain_over_rules_pct: Option<f64>,
}

/// What `tradeoff` writes to `tradeoff.json`.
#[derive(Clone, Debug, Serialize)]
pub struct TradeoffReport {
    /// The loop's case.
    pub case: u8,
    /// `Δt` (s).
    pub sample_time: f64,
    /// The load step of each load-step IAE, in output units.
    pub load_step: f32,
    /// What the sweep chose and why, one line.
    pub choice: String,
    /// One entry per load weight and bound, weights outer, bounds in
    /// increasing order.
    pub points: Vec<TradeoffPoint>,
    /// Wall time (s).
    pub wall_s: f64,
}

/// Checks a sweep of `Ms` bounds: finite, above 1, increasing, at most 32.
///
/// # Errors
/// [`Error::Invalid`] naming `--max-ms`.
pub fn check_sweep(sweep: &[f64]) -> Result<()> {
    if sweep.is_empty() || sweep.len() > 32 {
        return Err(Error::invalid("--max-ms takes 1 to 32 bounds"));
    }
    if let Some(bad) = sweep.iter().find(|m| !(m.is_finite() && **m > 1.0)) {
        return Err(Error::invalid(format!(
            "--max-ms {bad}: an Ms bound must be finite and above 1 (Ms ≥ 1 for every loop)"
        )));
    }
    if sweep.windows(2).any(|w| w[1] <= w[0]) {
        return Err(Error::invalid("--max-ms bounds must increase"));
    }
    Ok(())
}

/// Checks load weights: finite, ≥ 0, increasing, at most 8.
///
/// # Errors
/// [`Error::Invalid`] naming `--load`.
pub fn check_weights(weights: &[f64]) -> Result<()> {
    if weights.is_empty() || weights.len() > 8 {
        return Err(Error::invalid("--load takes 1 to 8 weights"));
    }
    if let Some(bad) = weights.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
        return Err(Error::invalid(format!(
            "--load {bad}: a load weight must be finite and ≥ 0"
        )));
    }
    if weights.windows(2).any(|w| w[1] <= w[0]) {
        return Err(Error::invalid("--load weights must increase"));
    }
    Ok(())
}

/// Runs the sweep for each `(load weight, loop)` of `weighted` (the same
/// loop with `[objective] load` set to each weight) and writes
/// `tradeoff.json` and `tradeoff.png` into `out` (which exists);
/// `progress` is called after each bound.
///
/// # Errors
/// The loop cannot be simulated; a file cannot be written.
pub fn tradeoff(
    weighted: &[(f64, LoopDefinition)],
    sweep: &[f64],
    out: &Path,
    mut progress: impl FnMut(),
) -> Result<TradeoffReport> {
    check_sweep(sweep)?;
    let Some((_, first)) = weighted.first() else {
        return Err(Error::invalid("--load takes 1 to 8 weights"));
    };
    let started = Instant::now();
    // Every weight's gains are scored on the same loop: the step alone, and
    // the load step of 10 % of the range after it.
    let step = first.step_only();
    let closed_loop = step.closed_loop()?;
    let mut scorer = Scorer::new(&step, &closed_loop)?;
    let mut rules = Vec::with_capacity(sweep.len());
    for &max_ms in sweep {
        rules.push(rules_with(&step, &closed_loop, &mut scorer, max_ms)?);
    }
    let mut points = Vec::with_capacity(sweep.len() * weighted.len());
    // `Ms` of each gain set looked at so far, by its bits: the same loop
    // under every weight (the walk for a larger bound, or another weight,
    // goes over points a smaller one has rated).
    let mut ms: HashMap<[u32; 3], f64> = HashMap::new();
    for (weight, definition) in weighted {
        let sim = definition.evaluation().simulator()?;
        // One map without a bound: each point's episode cost, and stability.
        let map = StabilityMap::compute(
            &sim,
            definition.case,
            &definition.grid,
            &Robustness::default(),
        );
        let mut by_cost: Vec<(f32, Gains)> = map
            .points
            .iter()
            .filter(|p| p.mse.is_finite() && !p.exact_unstable)
            .map(|p| (p.mse, p.gains))
            .collect();
        by_cost.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (&max_ms, rules) in sweep.iter().zip(&rules) {
            let bound = Robustness {
                max_ms: Some(max_ms),
                ..definition.robustness
            };
            let mut starts = Vec::new();
            for &(_, gains) in &by_cost {
                let key = [gains.kp(), gains.ti(), gains.td()].map(f32::to_bits);
                let rated = *ms
                    .entry(key)
                    .or_insert_with(|| closed_loop.margins(gains).max_sensitivity);
                if rated <= max_ms && bound.admits(&closed_loop, gains) {
                    starts.push(gains);
                    if starts.len() == STARTS {
                        break;
                    }
                }
            }
            let optimum = refine_optimum_from(&sim, definition.case, &map.grid, &bound, &starts);
            let tuned = optimum.map(|o| scorer.score(o.gains)).transpose()?;
            let step_cost = |s: &SweptGains| Some(f64::from(s.scored.mse));
            let below = |tuned: Option<f64>, rule: Option<f64>| {
                tuned.zip(rule).map(|(t, rule)| 100.0 * (1.0 - t / rule))
            };
            points.push(TradeoffPoint {
                load_weight: *weight,
                max_ms,
                tuned,
                objective_cost: optimum.map(|o| o.mse),
                simc_pi: rules.simc_pi,
                imc_pid: rules.imc_pid,
                gain_over_rules_pct: below(
                    tuned.and_then(|t| step_cost(&t)),
                    rules.best(step_cost),
                ),
                load_gain_over_rules_pct: below(
                    tuned.and_then(|t| t.scored.load_iae),
                    rules.best_load_iae(),
                ),
            });
            progress();
        }
    }
    let weights: Vec<String> = weighted.iter().map(|(w, _)| w.to_string()).collect();
    let choice = format!(
        "swept max_ms over {} bound(s) {}…{}{} at load weight(s) {}; each rule's τc chosen by bisection so that its Ms is the bound's; every gain set scored on the step alone and a load step of {} (10 % of the output range)",
        sweep.len(),
        sweep[0],
        sweep[sweep.len() - 1],
        if sweep == DEFAULT_SWEEP {
            " (the default sweep)"
        } else {
            ""
        },
        weights.join(", "),
        step.load_step()
    );
    let report = TradeoffReport {
        case: step.case.number(),
        sample_time: step.setup.sample_time,
        load_step: step.load_step(),
        choice,
        points,
        wall_s: started.elapsed().as_secs_f64(),
    };
    draw(&step, &report, &out.join("tradeoff.png"))?;
    write_file(
        &out.join("tradeoff.json"),
        report::to_string(&report)?.as_bytes(),
    )?;
    Ok(report)
}

/// SIMC PI and IMC PID at one `Ms`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RulesAtMs {
    /// SIMC PI at the `Ms`; `None` when no `τc` reaches it.
    pub simc_pi: Option<RuleAtMs>,
    /// IMC PID at the `Ms` (first-order reductions only).
    pub imc_pid: Option<RuleAtMs>,
}

impl RulesAtMs {
    /// The lower of the two rules' `value`; `None` when neither reaches the
    /// `Ms` or has a finite one.
    pub fn best(&self, value: impl Fn(&SweptGains) -> Option<f64>) -> Option<f64> {
        let least = [self.simc_pi, self.imc_pid]
            .iter()
            .flatten()
            .filter_map(|r| value(&r.swept))
            .fold(f64::INFINITY, f64::min);
        least.is_finite().then_some(least)
    }

    /// The lower load-step IAE of the two ([`Self::best`]).
    pub fn best_load_iae(&self) -> Option<f64> {
        self.best(|s| s.scored.load_iae)
    }
}

/// SIMC PI and IMC PID on `step`'s loop (the setpoint step alone) with
/// their `τc` chosen by bisection so that their `Ms` is `max_ms`, each
/// scored on the step and the 10 % load step: what `suite` sets beside a
/// tuned gain set at its own `Ms`.
///
/// # Errors
/// [`Error::Setup`] when the loop cannot be simulated.
pub fn rules_at_ms(step: &LoopDefinition, max_ms: f64) -> Result<RulesAtMs> {
    let closed_loop = step.closed_loop()?;
    let mut scorer = Scorer::new(step, &closed_loop)?;
    rules_with(step, &closed_loop, &mut scorer, max_ms)
}

fn rules_with(
    step: &LoopDefinition,
    closed_loop: &ClosedLoop,
    scorer: &mut Scorer<'_>,
    max_ms: f64,
) -> Result<RulesAtMs> {
    let reduction = Reduction::of(&step.setup.model);
    let dt = step.setup.sample_time;
    let at_ms = |r: &Reduction, rule: &dyn Fn(f64) -> Option<[f64; 3]>| -> Option<(f64, Gains)> {
        rule_at_ms(closed_loop, max_ms, r.time_scale(), rule)
    };
    let mut rule = |found: Option<(f64, Gains)>| -> Result<Option<RuleAtMs>> {
        found
            .map(|(tau_c, gains)| {
                Ok(RuleAtMs {
                    tau_c,
                    swept: scorer.score(gains)?,
                })
            })
            .transpose()
    };
    Ok(RulesAtMs {
        simc_pi: rule(reduction.and_then(|r| at_ms(&r, &|tc| Some(r.simc_pi_at(tc, dt)))))?,
        imc_pid: rule(reduction.and_then(|r| at_ms(&r, &|tc| r.imc_pid_at(tc, dt))))?,
    })
}

/// The `τc` at which `rule`'s gains have `Ms = max_ms` on `closed_loop`, and
/// those gains; `None` when no `τc` in `[scale/10⁴, 100·scale]` reaches it
/// (`scale` the reduction's `T + L`: the rule is too robust at its fastest,
/// or not robust enough at its slowest), or the rule gives no gains.
fn rule_at_ms(
    closed_loop: &ClosedLoop,
    max_ms: f64,
    scale: f64,
    rule: &dyn Fn(f64) -> Option<[f64; 3]>,
) -> Option<(f64, Gains)> {
    let gains = |tau_c: f64| -> Option<Gains> {
        let [kp, ti, td] = rule(tau_c)?;
        Gains::new(kp as f32, ti as f32, td as f32).ok()
    };
    // `Ms` of an unstable loop is no robustness at all: ∞.
    let ms = |tau_c: f64| -> f64 {
        gains(tau_c).map_or(f64::INFINITY, |g| {
            if closed_loop.spectral_radius(g) >= 1.0 {
                f64::INFINITY
            } else {
                closed_loop.margins(g).max_sensitivity
            }
        })
    };
    let (mut fast, mut slow) = ((scale / 1e4).ln(), (100.0 * scale).ln());
    // A faster loop (smaller τc) is less robust (larger Ms).
    if ms(fast.exp()) < max_ms || ms(slow.exp()) > max_ms {
        return None;
    }
    for _ in 0..BISECTIONS {
        let middle = 0.5 * (fast + slow);
        if ms(middle.exp()) > max_ms {
            fast = middle;
        } else {
            slow = middle;
        }
    }
    let tau_c = slow.exp();
    Some((tau_c, gains(tau_c)?))
}

/// Scores gain sets on the loop: the step's MSE and overshoot, margins,
/// load IAE and noise gain.
struct Scorer<'a> {
    definition: &'a LoopDefinition,
    closed_loop: &'a ClosedLoop,
    sim: sim::Simulator,
}

impl<'a> Scorer<'a> {
    fn new(definition: &'a LoopDefinition, closed_loop: &'a ClosedLoop) -> Result<Self> {
        Ok(Self {
            definition,
            closed_loop,
            sim: definition.evaluation().simulator()?,
        })
    }

    fn score(&mut self, gains: Gains) -> Result<SweptGains> {
        let episode = self.sim.episode(gains);
        let scored = ScoredGains::rated(gains, episode.metrics.mse, self.closed_loop)
            .all_day(self.definition, self.closed_loop)?;
        Ok(SweptGains {
            scored,
            overshoot_pct: episode.metrics.overshoot_pct,
        })
    }
}

fn draw(definition: &LoopDefinition, report: &TradeoffReport, path: &Path) -> Result<()> {
    let series =
        |name: String, weight: f64, pick: &dyn Fn(&TradeoffPoint) -> Option<SweptGains>| {
            TradeoffSeries {
                name,
                points: report
                    .points
                    .iter()
                    .filter(|p| p.load_weight == weight)
                    .filter_map(pick)
                    .filter_map(|s| {
                        let ms = s.scored.robustness?.margins.max_sensitivity;
                        Some((ms, f64::from(s.scored.mse), s.scored.load_iae?))
                    })
                    .collect(),
            }
        };
    let mut weights: Vec<f64> = report.points.iter().map(|p| p.load_weight).collect();
    weights.dedup();
    let first = weights.first().copied().unwrap_or(0.0);
    let mut lines: Vec<TradeoffSeries> = weights
        .iter()
        .map(|&w| {
            let name = if w == 0.0 {
                "tuned for the step (constrained optimum)".to_string()
            } else {
                format!("tuned for the step and load weight {w}")
            };
            series(name, w, &|p| p.tuned)
        })
        .collect();
    lines.push(series("SIMC PI, τc for the same Ms".into(), first, &|p| {
        p.simc_pi.map(|r| r.swept)
    }));
    lines.push(series("IMC PID, τc for the same Ms".into(), first, &|p| {
        p.imc_pid.map(|r| r.swept)
    }));
    // One weight: the sweep's most robust, middle and least robust tuned
    // points. Several: each weight's at the bound nearest Ms 2.
    let picks: Vec<(String, Gains)> = if weights.len() == 1 {
        let tuned: Vec<(f64, Gains)> = report
            .points
            .iter()
            .filter_map(|p| p.tuned.map(|t| (p.max_ms, t.scored.gains)))
            .collect();
        match tuned.len() {
            0 => Vec::new(),
            n => {
                let mut k = vec![0, n / 2, n - 1];
                k.dedup();
                k.into_iter()
                    .map(|i| (format!("tuned, Ms ≤ {}", tuned[i].0), tuned[i].1))
                    .collect()
            }
        }
    } else {
        weights
            .iter()
            .filter_map(|&w| {
                report
                    .points
                    .iter()
                    .filter(|p| p.load_weight == w && p.tuned.is_some())
                    .min_by(|a, b| (a.max_ms - 2.0).abs().total_cmp(&(b.max_ms - 2.0).abs()))
                    .and_then(|p| {
                        p.tuned.map(|t| {
                            (
                                format!("load weight {w}, Ms ≤ {}", p.max_ms),
                                t.scored.gains,
                            )
                        })
                    })
            })
            .take(4)
            .collect()
    };
    let mut responses = Vec::new();
    for (label, gains) in picks {
        responses.push((label, definition.load_episode(gains)?.y));
    }
    let figure = TradeoffFigure {
        title: format!(
            "What robustness costs: the step cost and the load-step IAE against Ms (load step {} at t = {} s)",
            report.load_step,
            f64::from(definition.setup.test.samples) * definition.setup.sample_time
        ),
        series: lines,
        sample_time: definition.setup.sample_time,
        setpoint: definition.setup.test.setpoint,
        responses,
    };
    atomically(path, |temporary| Ok(tradeoff_figure(temporary, &figure)?))
}
