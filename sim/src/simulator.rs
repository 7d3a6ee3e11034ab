//! The host-side closed loop: a discretised model, the real `SupervisedPid`,
//! and the step test, with measurement noise and load disturbances.

use crate::lanes::{LaneOutcome, run_step_tests};
use crate::stability::ClosedLoop;
use crate::{
    DiscreteModel, DiscretePlant, DynamicPlant, Episode, LoadDisturbance, ModelError, Plant,
    PlantModel, StepTest, run_step_test,
};
use crate::{Effort, SwitchRule};
use pid_core::{ConfigError, ControllerSettings, Gains, Lane, OutputLimits, PidConfig, PidLanes};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;
use std::fmt;
use supervisor_core::{
    AnyRule, EpisodeRecord, SEGMENTS, SupervisedPid, SupervisorConfig, SupervisorError, Trajectory,
};

/// Where the supervisor's benchmark `R_bmk` comes from (docs/SEMANTICS.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Benchmark {
    /// A given MSE (the paper: 15).
    Fixed(f32),
    /// This multiple of the MSE of one baseline episode without
    /// supervision (1: the episode's own MSE).
    BaselineTimes(f32),
}

/// Which way the controller acts (docs/SEMANTICS.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// `u` rises when `y` is below the setpoint: plants of positive gain.
    Direct,
    /// `u` rises when `y` is above the setpoint: plants of negative gain.
    /// The controller sees `−r` and `−y`, so its gains stay `≥ 0`.
    Reverse,
}

impl Direction {
    /// `+1` or `−1`: what the controller's view of `r` and `y` is
    /// multiplied by.
    pub fn sign(self) -> f32 {
        match self {
            Self::Direct => 1.0,
            Self::Reverse => -1.0,
        }
    }
}

/// Gaussian measurement noise, seeded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Standard deviation, in the units of `y`.
    pub std_dev: f32,
    /// Seed of the generator (PCG-64 MCG).
    pub seed: u64,
}

/// Everything that defines a simulated closed loop.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopSetup {
    /// Continuous plant.
    pub model: PlantModel,
    /// Sample time `Δt` (s).
    pub sample_time: f64,
    /// Setpoint and length of the step test.
    pub test: StepTest,
    /// Actuator limits.
    pub limits: OutputLimits,
    /// Controller action.
    pub direction: Direction,
    /// Baseline gains of the supervisor.
    pub baseline: Gains,
    /// `R_bmk`.
    pub benchmark: Benchmark,
    /// `λ`.
    pub lambda: f32,
    /// Whether the supervisor's check runs.
    pub supervised: bool,
    /// Measurement noise, if any.
    pub noise: Option<Noise>,
    /// Load disturbance, if any.
    pub disturbance: Option<LoadDisturbance>,
    /// The supervisor's switch rule.
    pub rule: SwitchRule,
    /// Whether the switch to the baseline is bumpless.
    pub bumpless_switch: bool,
    /// The other plausible plants of the model set (docs/LOOP.md): the
    /// episodes run on `model`; the robustness constraint must hold on
    /// these too ([`Simulator::closed_loop`]).
    pub model_set: Vec<PlantModel>,
    /// The controller's form: setpoint weight and derivative filter
    /// (SEMANTICS §3); the episodes run it, the exact loop holds the filter.
    pub controller: ControllerSettings,
    /// The effort part of every episode's cost, if any: the explored
    /// gains' noise amplification on `model` ([`Effort`]), added to the
    /// running reward in [`Outcome::mse`] and [`Episode::cost`]; the
    /// supervisor, which watches the episode's errors, does not see it.
    pub effort: Option<Effort>,
}

/// A loop that cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum SetupError {
    /// The plant model.
    Model(ModelError),
    /// The PID configuration.
    Pid(ConfigError),
    /// The supervisor settings.
    Supervisor(SupervisorError),
    /// Noise standard deviation not finite or negative.
    Noise,
}

impl fmt::Display for SetupError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Model(e) => write!(f, "plant: {e}"),
            Self::Pid(e) => write!(f, "controller: {e}"),
            Self::Supervisor(e) => write!(f, "supervisor: {e}"),
            Self::Noise => f.write_str("noise standard deviation must be finite and >= 0"),
        }
    }
}

impl std::error::Error for SetupError {}

impl From<ModelError> for SetupError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}
impl From<ConfigError> for SetupError {
    fn from(e: ConfigError) -> Self {
        Self::Pid(e)
    }
}
impl From<SupervisorError> for SetupError {
    fn from(e: SupervisorError) -> Self {
        Self::Supervisor(e)
    }
}

/// The outcome of an episode without trajectories (the fast path of maps
/// and training).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// The supervisor's record.
    pub record: EpisodeRecord,
    /// Gains the episode started with: the proposal, or the baseline when
    /// the proposal overflows the discrete law.
    pub explored: Gains,
    /// Gains in force at the end: the baseline once switched.
    pub implemented: Gains,
    /// The peak of `y` in the step's direction: `max y` for a positive
    /// setpoint, `−min y` for a negative one.
    pub peak: f32,
    /// The effort part of the cost ([`LoopSetup::effort`]; 0 without).
    pub effort: f32,
}

impl Outcome {
    /// The episode's cost: its MSE (the supervisor's running reward, its
    /// load part weighed where the objective weighs it) plus the effort
    /// part, if any.
    pub fn mse(&self) -> f32 {
        self.record.running_reward + self.effort
    }
}

/// A simulated closed loop, reused episode after episode.
///
/// ```
/// use sim::{Case, LoopSetup, Simulator};
/// let mut sim = Simulator::new(LoopSetup::paper(Case::One))?;
/// let baseline = sim.episode(sim::paper_baseline());
/// assert_eq!(baseline.y.len(), 200);
/// assert!(baseline.metrics.mse < 15.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Simulator {
    setup: LoopSetup,
    /// The plant as the controller sees it (negated for reverse action).
    discrete: DiscreteModel,
    plant: HostPlant,
    /// The step test as the controller sees it.
    test: StepTest,
    pid: PidConfig,
    supervisor: SupervisorConfig,
    benchmark_mse: f32,
    noise: Option<(Pcg64Mcg, Normal<f32>)>,
    /// The loops around `setup.model_set`, as the controller sees them.
    members: std::sync::Arc<[ClosedLoop]>,
    /// The exact loop the effort part is computed on, with `setup.effort`.
    effort: Option<(Effort, ClosedLoop)>,
}

impl Simulator {
    /// Discretises the plant, builds the controller, and for
    /// [`Benchmark::Auto`] runs the baseline episode that sets `R_bmk`.
    ///
    /// # Errors
    /// [`SetupError`] naming the part that is wrong.
    pub fn new(setup: LoopSetup) -> Result<Self, SetupError> {
        let discrete = seen_model(&setup)?;
        let plant = HostPlant::new(&discrete)?;
        let members = setup
            .model_set
            .iter()
            .map(|model| {
                let member = LoopSetup {
                    model: model.clone(),
                    model_set: Vec::new(),
                    ..setup.clone()
                };
                Ok(ClosedLoop::with_derivative_filter(
                    &seen_model(&member)?,
                    f64::from(setup.controller.derivative_filter),
                ))
            })
            .collect::<Result<Vec<_>, ModelError>>()?
            .into();
        let pid = setup
            .controller
            .pid_config(setup.limits, setup.sample_time as f32)?;
        let placeholder_benchmark = match setup.benchmark {
            Benchmark::Fixed(value) => value,
            Benchmark::BaselineTimes(_) => 1.0,
        };
        let supervisor = SupervisorConfig::new(
            setup.baseline,
            placeholder_benchmark,
            setup.lambda,
            setup.test.samples,
        )?
        .with_bumpless_switch(setup.bumpless_switch);
        let supervisor = match setup.disturbance {
            Some(d) if d.weight != 1.0 => supervisor.with_cost_weight(d.start, d.weight)?,
            _ => supervisor,
        };
        let noise = match setup.noise {
            None => None,
            Some(n) => {
                let normal = Normal::new(0.0, n.std_dev).map_err(|_| SetupError::Noise)?;
                Some((Pcg64Mcg::seed_from_u64(n.seed), normal))
            }
        };
        // The baseline's coefficients, checked once: `run` relies on it.
        SupervisedPid::new(&pid, &supervisor)?;
        let test = StepTest {
            setpoint: setup.direction.sign() * setup.test.setpoint,
            ..setup.test
        };
        let effort = setup.effort.map(|e| {
            (
                e,
                ClosedLoop::with_derivative_filter(
                    &discrete,
                    f64::from(setup.controller.derivative_filter),
                ),
            )
        });
        let mut sim = Self {
            pid,
            supervisor,
            benchmark_mse: placeholder_benchmark,
            setup,
            discrete,
            plant,
            test,
            noise,
            members,
            effort,
        };
        if let Benchmark::BaselineTimes(factor) = sim.setup.benchmark {
            let mse = sim
                .run(sim.setup.baseline, false, |_, _, _| {})
                .record
                .running_reward;
            let benchmark = factor * mse;
            sim.supervisor = sim.supervisor.with_benchmark(benchmark)?;
            sim.benchmark_mse = benchmark;
        }
        let trajectory = if sim.setup.rule.needs_trajectory() {
            Some(sim.benchmark_trajectory()?)
        } else {
            None
        };
        if let Some(rule) = sim.setup.rule.rule(trajectory) {
            sim.supervisor = sim.supervisor.with_rule(rule)?;
        }
        Ok(sim)
    }

    /// The baseline's noise-free, unsupervised running cost at the end of
    /// each segment of the episode (the trajectory rule's benchmark),
    /// accumulated as the core accumulates `RR`.
    fn benchmark_trajectory(&mut self) -> Result<Trajectory, SetupError> {
        let len = self.setup.test.samples;
        #[allow(clippy::cast_precision_loss)] // T ≤ 2²⁴: exact in f32
        let inverse_len = 1.0 / len as f32;
        let setpoint = self.setup.test.setpoint;
        let mut cost = [0.0f32; SEGMENTS as usize];
        let (mut running, mut segment) = (0.0f32, 0usize);
        let end = |k: usize| ((k as u64 + 1) * u64::from(len) / u64::from(SEGMENTS)) as u32;
        let noise = self.noise.take();
        let config = self.supervisor;
        self.run(self.setup.baseline, false, |n, y, _| {
            let e = setpoint - y;
            running += e * e * config.cost_weight(n) * inverse_len;
            while segment < cost.len() && n + 1 == end(segment) {
                cost[segment] = running;
                segment += 1;
            }
        });
        self.noise = noise;
        Ok(Trajectory::from_running_cost(cost)?)
    }

    fn run(
        &mut self,
        gains: Gains,
        supervised: bool,
        mut observe: impl FnMut(u32, f32, f32),
    ) -> Outcome {
        let Ok(mut controller) =
            SupervisedPid::<AnyRule>::with_rule_state(&self.pid, &self.supervisor)
        else {
            unreachable!("the baseline was checked in Simulator::new");
        };
        controller.set_supervision(supervised);
        // Gains that overflow the discrete law run as the baseline, which the
        // outcome shows (explored = implemented = baseline).
        let explored = match controller.start_episode(gains) {
            Ok(()) => gains,
            Err(_) => self.setup.baseline,
        };
        // The loop sees σ·y against σ·r; what is observed and the peak are
        // in the user's units (σ² = 1 exactly).
        let sign = self.setup.direction.sign();
        let toward = if self.test.setpoint < 0.0 { -1.0 } else { 1.0 };
        let mut peak = f32::NEG_INFINITY;
        let mut observe = |n: u32, seen_y: f32, u: f32| {
            let toward_y = toward * seen_y;
            if toward_y > peak {
                peak = toward_y;
            }
            observe(n, sign * seen_y, u);
        };
        let (test, disturbance, noise) = (self.test, self.setup.disturbance, &mut self.noise);
        let record = match &mut self.plant {
            HostPlant::Small(plant) => step_test(
                plant,
                &mut controller,
                test,
                disturbance,
                noise,
                &mut observe,
            ),
            HostPlant::Any(plant) => step_test(
                plant,
                &mut controller,
                test,
                disturbance,
                noise,
                &mut observe,
            ),
        };
        let implemented = if record.switched_at.is_some() {
            self.setup.baseline
        } else {
            explored
        };
        Outcome {
            record,
            explored,
            implemented,
            peak,
            effort: self.effort(explored),
        }
    }

    /// The effort part of the cost of an episode that explored `gains`
    /// ([`LoopSetup::effort`]): 0 without one.
    pub fn effort(&self, gains: Gains) -> f32 {
        self.effort.as_ref().map_or(0.0, |(effort, closed_loop)| {
            effort.cost(closed_loop.noise_power(gains))
        })
    }

    /// One episode with `gains`, trajectories and metrics recorded.
    pub fn episode(&mut self, gains: Gains) -> Episode {
        let len = self.setup.test.samples as usize;
        let (mut y, mut u) = (Vec::with_capacity(len), Vec::with_capacity(len));
        let outcome = self.run(gains, self.setup.supervised, |_, yn, un| {
            y.push(yn);
            u.push(un);
        });
        Episode::from_trajectories(
            self.setup.test.setpoint,
            self.setup.sample_time,
            y,
            u,
            outcome.record,
            outcome.explored,
            outcome.implemented,
        )
        .with_effort(outcome.effort)
    }

    /// One episode without recording trajectories.
    pub fn outcome(&mut self, gains: Gains) -> Outcome {
        self.run(gains, self.setup.supervised, |_, _, _| {})
    }

    /// One episode with the supervisor off, whatever the setup says (the
    /// stability map's and the optimiser's episodes).
    pub fn unsupervised_outcome(&mut self, gains: Gains) -> Outcome {
        self.run(gains, false, |_, _, _| {})
    }

    /// [`Simulator::unsupervised_outcome`] for up to `L::LANES` gain sets
    /// at once, one per SIMD lane ([`crate::F32x8`]): the same bits per lane,
    /// several times faster. `None` when the setup has measurement noise
    /// (one noise stream per loop, drawn in its own order), a gain set
    /// overflows the discrete law, or `gains` is empty or longer than
    /// `L::LANES`: run those one at a time.
    pub fn unsupervised_lanes<L: Lane>(&self, gains: &[Gains]) -> Option<Vec<LaneOutcome>> {
        let first = *gains.first()?;
        if self.noise.is_some() || gains.len() > L::LANES {
            return None;
        }
        let lane_gains = |i: usize| gains.get(i).copied().unwrap_or(first);
        let mut controller = PidLanes::<L>::new(&self.pid, lane_gains).ok()?;
        let (test, disturbance) = (self.test, self.setup.disturbance);
        let (mse, peak) = match &self.plant {
            HostPlant::Small(plant) => {
                let (a, b, c) = plant.matrices();
                let mut lanes = DiscretePlant::<2, 128, L>::new(*a, *b, *c, plant.delay()).ok()?;
                run_step_tests(&mut lanes, &mut controller, test, disturbance)
            }
            HostPlant::Any(plant) => {
                let mut lanes = plant.with_lanes::<L>();
                run_step_tests(&mut lanes, &mut controller, test, disturbance)
            }
        };
        Some(
            (0..gains.len())
                .map(|i| LaneOutcome {
                    mse: mse.lane(i) + self.effort(gains[i]),
                    peak: peak.lane(i),
                })
                .collect(),
        )
    }

    /// Changes the plant gain to `factor ×` the setup model's, by
    /// discretising the scaled model again; the plant is at rest after it.
    ///
    /// # Errors
    /// A non-finite factor.
    pub fn set_gain_factor(&mut self, factor: f64) -> Result<(), SetupError> {
        let scaled = LoopSetup {
            model: self.setup.model.with_gain_factor(factor)?,
            ..self.setup.clone()
        };
        self.discrete = seen_model(&scaled)?;
        self.plant = HostPlant::new(&self.discrete)?;
        if let Some((_, closed_loop)) = &mut self.effort {
            *closed_loop = ClosedLoop::with_derivative_filter(
                &self.discrete,
                f64::from(self.setup.controller.derivative_filter),
            );
        }
        Ok(())
    }

    /// `R_bmk` in force.
    pub fn benchmark_mse(&self) -> f32 {
        self.benchmark_mse
    }

    /// The switch threshold `λ·R_bmk` in force, on the MSE scale: the
    /// supervisor's own.
    pub fn threshold(&self) -> f32 {
        self.supervisor.threshold()
    }

    /// The supervisor's rule, with the trajectory measured on the
    /// benchmark episode when the rule has one.
    pub fn rule(&self) -> &supervisor_core::Rule {
        self.supervisor.rule()
    }

    /// The setup.
    pub fn setup(&self) -> &LoopSetup {
        &self.setup
    }

    /// The discretised plant in force, as the controller sees it: negated
    /// for reverse action, so that its closed loop is the one that runs.
    pub fn discrete_model(&self) -> &DiscreteModel {
        &self.discrete
    }

    /// The exact closed loop around the plant, with the loops around the
    /// model set's other plants as its members.
    pub fn closed_loop(&self) -> ClosedLoop {
        ClosedLoop::with_derivative_filter(
            &self.discrete,
            f64::from(self.setup.controller.derivative_filter),
        )
        .with_members(self.members.clone())
    }
}

/// The plant the host steps: the fixed-size one where the model fits it
/// (order ≤ 2, delay < 128 samples: the paper's loop and most process
/// loops), whose stepping the compiler unrolls; the run-time-sized one
/// otherwise. Both compute the same bits (`tests/plant.rs`).
#[derive(Clone, Debug)]
#[expect(
    clippy::large_enum_variant,
    reason = "one per simulator; inline, the stepping loop reads it without an indirection"
)]
enum HostPlant {
    Small(DiscretePlant<2, 128>),
    Any(DynamicPlant),
}

impl HostPlant {
    fn new(discrete: &DiscreteModel) -> Result<Self, ModelError> {
        Ok(match discrete.plant() {
            Ok(small) => Self::Small(small),
            Err(_) => Self::Any(discrete.dynamic_plant()?),
        })
    }
}

/// [`run_step_test`] with the simulator's noise, if any.
fn step_test<P: Plant>(
    plant: &mut P,
    controller: &mut SupervisedPid<'_, AnyRule>,
    test: StepTest,
    disturbance: Option<LoadDisturbance>,
    noise: &mut Option<(Pcg64Mcg, Normal<f32>)>,
    observe: impl FnMut(u32, f32, f32),
) -> EpisodeRecord {
    match noise {
        None => run_step_test(plant, controller, test, disturbance, || 0.0, observe),
        Some((rng, normal)) => run_step_test(
            plant,
            controller,
            test,
            disturbance,
            || normal.sample(rng),
            observe,
        ),
    }
}

fn seen_model(setup: &LoopSetup) -> Result<DiscreteModel, ModelError> {
    let discrete = setup.model.discretize(setup.sample_time)?;
    Ok(match setup.direction {
        Direction::Direct => discrete,
        Direction::Reverse => discrete.negated(),
    })
}
