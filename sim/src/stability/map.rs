//! Stability maps over a grid of the tuning ranges, computed in parallel.

use super::{Robustness, Scratch, heuristic_unstable};
use crate::{Case, F32x8, LaneOutcome, Simulator};
use pid_core::{Gains, Lane, ParamRanges};
use rayon::prelude::*;

/// A grid over the tuning ranges: the map's and the optimum's search space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpec {
    /// The ranges the grid spans.
    pub ranges: ParamRanges,
    /// Step of the `Kp`, `τI` and `τD` axes.
    pub steps: [f32; 3],
}

impl GridSpec {
    /// The same step on every axis.
    pub fn uniform(ranges: ParamRanges, step: f32) -> Self {
        Self {
            ranges,
            steps: [step; 3],
        }
    }

    /// `divisions` intervals along every axis.
    pub fn divided(ranges: ParamRanges, divisions: u32) -> Self {
        let step = |r: pid_core::ParamRange| (r.max - r.min) / divisions as f32;
        Self {
            ranges,
            steps: [step(ranges.kp), step(ranges.ti), step(ranges.td)],
        }
    }

    /// An upper bound on [`GridSpec::points`]' length, computed without
    /// building the grid (saturating at `u64::MAX`): what a caller checks
    /// a size limit against first (a step of 10⁻⁹ asked for 10¹⁹ points).
    ///
    /// ```
    /// use sim::{Case, stability::GridSpec};
    /// let grid = GridSpec::paper();
    /// assert!(grid.count(Case::Two) >= grid.points(Case::Two).len() as u64);
    /// let tiny = GridSpec::uniform(grid.ranges, 1e-9);
    /// assert!(tiny.count(Case::Two) > 1 << 60);
    /// ```
    pub fn count(&self, case: Case) -> u64 {
        let axis = |r: pid_core::ParamRange, step: f32| -> u64 {
            let n = ((f64::from(r.max) - f64::from(r.min)) / f64::from(step) + 1e-4).floor();
            if n.is_finite() && n >= 0.0 {
                // Saturates: `as` clamps a float beyond u64's range.
                (n as u64).saturating_add(1)
            } else {
                u64::MAX
            }
        };
        let [kp_step, ti_step, td_step] = self.steps;
        let td = match case {
            Case::One => 1,
            Case::Two => axis(self.ranges.td, td_step),
        };
        axis(self.ranges.kp, kp_step)
            .saturating_mul(axis(self.ranges.ti, ti_step))
            .saturating_mul(td)
    }

    /// The grid of `case`: `Kp`, `τI` and `τD` (Case 2) or `2τI/3` (Case 1)
    /// at `min + i·step` up to `max`, without `τI = 0` (no integral action
    /// is no tuning of it). Values are `min + i·step`, not sums, so the grid
    /// does not drift.
    ///
    /// ```
    /// use sim::{Case, stability::GridSpec};
    /// assert_eq!(GridSpec::paper().points(Case::One).len(), 51 * 75);
    /// assert_eq!(GridSpec::paper().points(Case::Two).len(), 195_075);
    /// ```
    pub fn points(&self, case: Case) -> Vec<Gains> {
        let axis = |r: pid_core::ParamRange, step: f32, skip_zero: bool| -> Vec<f32> {
            let (lo, step) = (f64::from(r.min), f64::from(step));
            let last = ((f64::from(r.max) - lo) / step + 1e-4).floor() as i64;
            (0..=last.max(0))
                .map(|i| (lo + i as f64 * step) as f32)
                .filter(|&v| !(skip_zero && v == 0.0))
                .collect()
        };
        let [kp_step, ti_step, td_step] = self.steps;
        let kps = axis(self.ranges.kp, kp_step, false);
        let tis = axis(self.ranges.ti, ti_step, true);
        let tds = match case {
            Case::One => vec![0.0],
            Case::Two => axis(self.ranges.td, td_step, false),
        };
        let mut points = Vec::with_capacity(kps.len() * tis.len() * tds.len());
        for &kp in &kps {
            for &ti in &tis {
                for &td in &tds {
                    if let Ok(gains) = case.gains(kp, ti, td) {
                        points.push(gains);
                    }
                }
            }
        }
        points
    }
}

/// The outcome of one grid point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointResult {
    /// The gains.
    pub gains: Gains,
    /// MSE of its own episode, supervisor off.
    pub mse: f32,
    /// The peak of `y` in that episode ([`crate::Outcome::peak`]).
    pub peak: f32,
    /// Unstable by the paper's rule (cost above `R_bmk` with overshoot).
    pub heuristic_unstable: bool,
    /// Unstable by the spectral radius (≥ 1).
    pub exact_unstable: bool,
    /// Outside the map's robustness constraint (unstable included).
    pub violates_robustness: bool,
}

/// The fractions and the best point of a map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapSummary {
    /// Fraction of points unstable by the paper's rule.
    pub heuristic_unstable_fraction: f64,
    /// Fraction of points unstable by the spectral radius.
    pub exact_unstable_fraction: f64,
    /// Fraction of points outside the robustness constraint.
    pub robustness_violation_fraction: f64,
    /// The point of least MSE that meets the robustness constraint.
    pub grid_best: PointResult,
}

/// Every grid point of a case with both criteria.
#[derive(Clone, Debug, PartialEq)]
pub struct StabilityMap {
    /// The case.
    pub case: Case,
    /// The grid.
    pub grid: GridSpec,
    /// The cost bound of the paper's rule (the loop's `R_bmk`).
    pub threshold: f32,
    /// The robustness constraint the points were checked against.
    pub robustness: Robustness,
    /// One result per grid point, in the order of [`GridSpec::points`].
    pub points: Vec<PointResult>,
}

impl StabilityMap {
    /// Runs every grid point's episode (supervisor off, `sim`'s limits) and
    /// the exact test, in parallel on rayon's pool. The paper's rule uses
    /// `sim`'s `R_bmk` as its cost bound; each point is checked against
    /// `robustness` (nothing to check when it is inactive).
    pub fn compute(sim: &Simulator, case: Case, grid: &GridSpec, robustness: &Robustness) -> Self {
        let closed_loop = sim.closed_loop();
        let setpoint = sim.setup().test.setpoint;
        let threshold = sim.benchmark_mse();
        let points = grid
            .points(case)
            .par_chunks(F32x8::LANES)
            .map_init(
                || (sim.clone(), Scratch::default()),
                |(sim, scratch), chunk| {
                    // Eight grid points per SIMD batch; one at a time when the
                    // setup cannot batch (noise, a gain set that overflows).
                    let outcomes = sim.unsupervised_lanes::<F32x8>(chunk).unwrap_or_else(|| {
                        chunk
                            .iter()
                            .map(|&gains| {
                                let outcome = sim.unsupervised_outcome(gains);
                                LaneOutcome {
                                    mse: outcome.mse(),
                                    peak: outcome.peak,
                                }
                            })
                            .collect()
                    });
                    chunk
                        .iter()
                        .zip(outcomes)
                        .map(|(&gains, outcome)| PointResult {
                            gains,
                            mse: outcome.mse,
                            peak: outcome.peak,
                            heuristic_unstable: heuristic_unstable(
                                outcome.mse,
                                outcome.peak,
                                setpoint,
                                threshold,
                            ),
                            exact_unstable: closed_loop.is_unstable_with(gains, scratch),
                            violates_robustness: robustness.is_active()
                                && !robustness.admits(&closed_loop, gains),
                        })
                        .collect::<Vec<_>>()
                },
            )
            .flatten()
            .collect();
        Self {
            case,
            grid: *grid,
            threshold,
            robustness: *robustness,
            points,
        }
    }

    /// The `k` points of least MSE that meet the robustness constraint,
    /// best first: starts for the optimum's refinement.
    pub fn best_points(&self, k: usize) -> Vec<PointResult> {
        let mut admitted: Vec<PointResult> = self
            .points
            .iter()
            .filter(|p| p.mse.is_finite() && !p.violates_robustness)
            .copied()
            .collect();
        admitted.sort_by(|a, b| a.mse.total_cmp(&b.mse));
        admitted.truncate(k);
        admitted
    }

    /// Fractions of unstable points and the best point; `None` for a map
    /// with no point that meets the robustness constraint.
    pub fn summary(&self) -> Option<MapSummary> {
        let total = self.points.len() as f64;
        let count = |f: fn(&PointResult) -> bool| {
            self.points.iter().filter(|p| f(p)).count() as f64 / total
        };
        let grid_best = *self
            .points
            .iter()
            .filter(|p| p.mse.is_finite() && !p.violates_robustness)
            .min_by(|a, b| a.mse.total_cmp(&b.mse))?;
        Some(MapSummary {
            heuristic_unstable_fraction: count(|p| p.heuristic_unstable),
            exact_unstable_fraction: count(|p| p.exact_unstable),
            robustness_violation_fraction: count(|p| p.violates_robustness),
            grid_best,
        })
    }
}
