//! The global optimum within the ranges: the best grid point, refined by
//! Nelder–Mead (argmin) on the episode's MSE.

use crate::stability::{ClosedLoop, GridSpec, Robustness};
use crate::{Case, Simulator};
use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::neldermead::NelderMead;
use pid_core::Gains;
use std::cell::RefCell;

/// A gain set and its episode MSE (supervisor off).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Optimum {
    /// The gains.
    pub gains: Gains,
    /// Their episode's MSE.
    pub mse: f32,
}

struct Problem {
    sim: RefCell<Simulator>,
    case: Case,
    grid: GridSpec,
    robustness: Robustness,
    closed_loop: ClosedLoop,
    /// An admissible gain set that outside points are projected towards.
    anchor: Gains,
}

impl Problem {
    /// Projects a parameter vector into the ranges, so that the simplex may
    /// step outside and still be scored by a real episode.
    fn gains(&self, p: &[f64]) -> Gains {
        let r = self.grid.ranges;
        // A non-finite coordinate (a simplex gone astray) counts as the bound.
        let clamp = |i: usize, lo: f32, hi: f32| {
            p.get(i)
                .filter(|v| v.is_finite())
                .map_or(lo, |&v| (v as f32).clamp(lo, hi))
        };
        let (kp, ti, td) = (
            clamp(0, r.kp.min, r.kp.max),
            clamp(1, r.ti.min, r.ti.max),
            clamp(2, r.td.min, r.td.max),
        );
        self.case
            .gains(kp, ti, td)
            .unwrap_or_else(|_| unreachable!("clamped into valid ranges"))
    }

    fn mse(&self, gains: Gains) -> f32 {
        self.sim.borrow_mut().unsupervised_outcome(gains).mse()
    }
}

impl CostFunction for Problem {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Self::Param) -> Result<f64, Error> {
        let gains = self.gains(p);
        // Outside the constraint: the cost of the admissible point nearest
        // it, times how far outside it is — continuous at the edge, where
        // a constrained optimum lies, so the simplex can settle on it.
        let excess = self.robustness.excess(&self.closed_loop, gains);
        if excess > 1.0 {
            let inside = self
                .robustness
                .project(&self.closed_loop, self.anchor, gains);
            return Ok(f64::from(self.mse(inside)) * excess);
        }
        Ok(f64::from(self.mse(gains)))
    }
}

/// The best of [`refine_optimum`] from each of `starts` (e.g. a map's
/// best grid points); `None` without a start. One start is the paper's
/// reference; under a robustness constraint the optimum lies on its edge,
/// where local searches from different grid points end at different
/// points.
pub fn refine_optimum_from(
    sim: &Simulator,
    case: Case,
    grid: &GridSpec,
    robustness: &Robustness,
    starts: &[Gains],
) -> Option<Optimum> {
    starts
        .iter()
        .map(|&start| refine_optimum(sim, case, grid, robustness, start))
        .min_by(|a, b| a.mse.total_cmp(&b.mse))
}

/// Refines `start` (e.g. the best grid point) to the local optimum of MSE
/// within the grid's ranges; returns `start` itself if nothing better is
/// found, and only through gain sets `robustness` admits. The first simplex
/// steps one grid step along each axis, towards the middle of its range.
///
/// ```
/// use sim::{Case, LoopSetup, Simulator, refine_optimum};
/// use sim::stability::{GridSpec, Robustness};
/// let sim = Simulator::new(LoopSetup::paper(Case::Two))?;
/// let start = pid_core::Gains::new(3.0, 12.0, 4.0)?;
/// let best = refine_optimum(&sim, Case::Two, &GridSpec::paper(), &Robustness::default(), start);
/// let mut check = sim.clone();
/// assert!(best.mse <= check.unsupervised_outcome(start).mse());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn refine_optimum(
    sim: &Simulator,
    case: Case,
    grid: &GridSpec,
    robustness: &Robustness,
    start: Gains,
) -> Optimum {
    let problem = Problem {
        sim: RefCell::new(sim.clone()),
        case,
        grid: *grid,
        robustness: *robustness,
        closed_loop: sim.closed_loop(),
        anchor: start,
    };
    let start_mse = problem.mse(start);
    let x0: Vec<f64> = [start.kp(), start.ti(), start.td()]
        .iter()
        .take(case.dims())
        .map(|&v| f64::from(v))
        .collect();
    let r = grid.ranges;
    let middles = [r.kp, r.ti, r.td].map(|a| f64::from(a.min + (a.max - a.min) / 2.0));
    let mut simplex = vec![x0.clone()];
    for (i, (&step, middle)) in grid.steps.iter().zip(middles).enumerate().take(x0.len()) {
        let mut vertex = x0.clone();
        // The step as written (0.2, not f32's 0.2000000030): its shortest
        // decimal form read as f64.
        let step: f64 = step.to_string().parse().unwrap_or(f64::from(step));
        vertex[i] += if vertex[i] > middle { -step } else { step };
        simplex.push(vertex);
    }
    let refined = NelderMead::new(simplex)
        .with_sd_tolerance(1e-10)
        .ok()
        .and_then(|solver| {
            Executor::new(problem, solver)
                .configure(|state| state.max_iters(400))
                .run()
                .ok()
        })
        .and_then(|result| {
            let problem = result.problem.problem.as_ref()?;
            let best = result.state.best_param.as_ref()?;
            let gains = problem.robustness.project(
                &problem.closed_loop,
                problem.anchor,
                problem.gains(best),
            );
            Some(Optimum {
                gains,
                mse: problem.mse(gains),
            })
        });
    match refined {
        Some(o) if o.mse < start_mse => o,
        _ => Optimum {
            gains: start,
            mse: start_mse,
        },
    }
}
