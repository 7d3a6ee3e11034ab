//! Stability maps over the paper's grids (SPEC §8.3), computed in parallel.

use super::{ClosedLoop, Scratch, heuristic_unstable};
use crate::{Case, F32x8, LaneOutcome, PAPER_RANGES, Simulator};
use pid_core::Gains;
use pid_core::Lane;
use rayon::prelude::*;

/// A grid point: the gains of one episode.
pub type GridPoint = Gains;

/// The grid of `case` at `step`: `Kp` from 0 to 10, `τI` from `step` to 15,
/// `τD` from 0 to 10 (Case 2) or `2τI/3` (Case 1). Values are `i·step`, not
/// sums, so the grid does not drift.
///
/// ```
/// use sim::{Case, stability::grid};
/// assert_eq!(grid(Case::One, 0.2).len(), 51 * 75);
/// assert_eq!(grid(Case::Two, 0.2).len(), 195_075);
/// ```
pub fn grid(case: Case, step: f32) -> Vec<GridPoint> {
    let ranges = PAPER_RANGES;
    let axis = |from: f32, to: f32| -> Vec<f32> {
        let first = (f64::from(from) / f64::from(step)).round() as i64;
        let last = (f64::from(to) / f64::from(step) + 1e-4).floor() as i64;
        (first.max(0)..=last)
            .map(|i| (i as f64 * f64::from(step)) as f32)
            .collect()
    };
    let kps = axis(ranges.kp.min, ranges.kp.max);
    let tis = axis(ranges.ti.min.max(step), ranges.ti.max);
    let tds = match case {
        Case::One => vec![0.0],
        Case::Two => axis(ranges.td.min, ranges.td.max),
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

/// The outcome of one grid point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointResult {
    /// The gains.
    pub gains: Gains,
    /// MSE of its own episode, supervisor off.
    pub mse: f32,
    /// `max y` of that episode.
    pub max_y: f32,
    /// Unstable by the paper's rule.
    pub heuristic_unstable: bool,
    /// Unstable by the spectral radius (≥ 1).
    pub exact_unstable: bool,
}

/// The fractions and the best point of a map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapSummary {
    /// Fraction of points unstable by the paper's rule.
    pub heuristic_unstable_fraction: f64,
    /// Fraction of points unstable by the spectral radius.
    pub exact_unstable_fraction: f64,
    /// The point of least MSE.
    pub grid_best: PointResult,
}

/// Every grid point of a case with both criteria.
#[derive(Clone, Debug, PartialEq)]
pub struct StabilityMap {
    /// The case.
    pub case: Case,
    /// Grid step.
    pub step: f32,
    /// One result per grid point, in the order of [`grid`].
    pub points: Vec<PointResult>,
}

impl StabilityMap {
    /// Runs every grid point's episode (supervisor off, `sim`'s limits) and
    /// the exact test, in parallel on rayon's pool.
    pub fn compute(sim: &Simulator, case: Case, step: f32) -> Self {
        let closed_loop = ClosedLoop::new(sim.discrete_model());
        let setpoint = sim.setup().test.setpoint;
        let points = grid(case, step)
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
                                    max_y: outcome.max_y,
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
                            max_y: outcome.max_y,
                            heuristic_unstable: heuristic_unstable(
                                outcome.mse,
                                outcome.max_y,
                                setpoint,
                            ),
                            exact_unstable: closed_loop.is_unstable_with(gains, scratch),
                        })
                        .collect::<Vec<_>>()
                },
            )
            .flatten()
            .collect();
        Self { case, step, points }
    }

    /// Fractions of unstable points and the best point; `None` for an
    /// empty map.
    pub fn summary(&self) -> Option<MapSummary> {
        let total = self.points.len() as f64;
        let count = |f: fn(&PointResult) -> bool| {
            self.points.iter().filter(|p| f(p)).count() as f64 / total
        };
        let grid_best = *self
            .points
            .iter()
            .filter(|p| p.mse.is_finite())
            .min_by(|a, b| a.mse.total_cmp(&b.mse))?;
        Some(MapSummary {
            heuristic_unstable_fraction: count(|p| p.heuristic_unstable),
            exact_unstable_fraction: count(|p| p.exact_unstable),
            grid_best,
        })
    }
}
