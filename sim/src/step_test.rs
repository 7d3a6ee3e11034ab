//! One episode of SEMANTICS §4 — a closed-loop step test — driving the real
//! `SupervisedPid`. `no_std`: firmware runs this same loop.

use crate::Plant;
use supervisor_core::{EpisodeRecord, RuleState, SupervisedPid};

/// The step test: constant setpoint for `samples` samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepTest {
    /// Setpoint `r` (the paper: 7.5).
    pub setpoint: f32,
    /// Episode length `T` (the paper: 200).
    pub samples: u32,
}

/// A step of `magnitude` added to the plant input from sample `start` on,
/// and the weight of the episode's squared errors from then on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadDisturbance {
    /// First sample with the disturbance.
    pub start: u32,
    /// Size, in the units of `u`.
    pub magnitude: f32,
    /// Weight of each squared error from `start` on in the episode's cost
    /// (1: the plain MSE): an `[objective]` episode weighs its load part
    /// against its setpoint part (SEMANTICS §4). The simulator's
    /// supervisor accumulates it (`SupervisorConfig::with_cost_weight`);
    /// [`run_step_test`] applies only the step.
    pub weight: f32,
}

impl LoadDisturbance {
    /// A step of `magnitude` from sample `start` on, the cost unweighted.
    pub const fn step(start: u32, magnitude: f32) -> Self {
        Self {
            start,
            magnitude,
            weight: 1.0,
        }
    }
}

/// Runs one step test from rest. The controller must be at the start of its
/// episode ([`SupervisedPid::start_episode`]); the plant is reset here.
///
/// Per sample `n` (SEMANTICS §4): `y_n` is measured (plus `noise()`); the
/// controller's supervisor check, control law and running reward run in
/// [`SupervisedPid::update`]; `observe(n, y_n, u_n)` sees the sample; the
/// plant advances with `u_n` (plus the disturbance) entering its delay line.
///
/// ```
/// use pid_core::{Gains, OutputLimits, PidConfig};
/// use sim::{DiscretePlant, StepTest, run_step_test};
/// use supervisor_core::{SupervisedPid, SupervisorConfig};
/// let mut plant = DiscretePlant::<1, 4>::new([[0.5]], [0.5], [1.0], 2)?;
/// let gains = Gains::new(0.5, 2.0, 0.0)?;
/// let pid = PidConfig::new(OutputLimits::new(0.0, 10.0)?, 1.0)?;
/// let supervisor = SupervisorConfig::new(gains, 1.0, 1.0, 50)?;
/// let mut c = SupervisedPid::new(&pid, &supervisor)?;
/// let mut last = 0.0;
/// let record = run_step_test(&mut plant, &mut c, StepTest { setpoint: 1.0, samples: 50 },
///     None, || 0.0, |_, y, _| last = y);
/// assert!((last - 1.0).abs() < 0.05);
/// assert_eq!(record.samples, 50);
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[inline]
pub fn run_step_test<P: Plant, S: RuleState>(
    plant: &mut P,
    controller: &mut SupervisedPid<'_, S>,
    test: StepTest,
    disturbance: Option<LoadDisturbance>,
    mut noise: impl FnMut() -> f32,
    mut observe: impl FnMut(u32, f32, f32),
) -> EpisodeRecord {
    plant.reset();
    let (load_from, load) = disturbance.map_or((u32::MAX, 0.0), |d| (d.start, d.magnitude));
    for n in 0..test.samples {
        let measured = plant.output() + noise();
        let u = controller
            .update(test.setpoint, measured)
            .unwrap_or_else(|fault| fault.output);
        observe(n, measured, u);
        plant.step(if n >= load_from { u + load } else { u });
    }
    controller.record()
}
