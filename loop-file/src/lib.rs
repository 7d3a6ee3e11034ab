//! The loop file: `[plant]`, `[loop]`, `[baseline]`, `[ranges]` and
//! `[supervisor]`, read by every subcommand, and their resolution into a
//! [`LoopDefinition`] with every setting the file leaves out derived from the
//! plant (docs/LOOP.md).
//!
//! Without `[plant]` the loop is the paper's (its plant and every setting of
//! it), and the other tables override its keys. With `[plant]` nothing of the
//! paper is used: the baseline, `R_bmk`, the ranges and the episode length
//! follow from the plant.
//!
//! ```
//! use loop_file::LoopFile;
//! use sim::Case;
//!
//! // No [plant]: the paper's loop, every setting the paper's.
//! let definition = LoopFile::default().resolve(Case::Two).unwrap();
//! assert!(definition.paper);
//! assert_eq!(definition.setup.sample_time, 1.0);
//! ```

#![deny(missing_docs)]

mod derived;
mod error;
mod form;
mod keys;
mod reference;
pub mod table;

pub use derived::{
    DEFAULT_MAX_MS, DEFAULT_R_BMK_FACTOR, EPISODE_RESIDENCE_TIMES, GRID_DIVISIONS,
    MAX_DERIVED_SAMPLES, MIN_DERIVED_SAMPLES, RANGE_FACTOR,
};
pub use keys::{
    BaselineKeys, ControllerKeys, DirectionSpec, FormValue, LoopKeys, ModelSetKeys, ObjectiveKeys,
    PlantSpec, RangesKeys, SupervisorKeys, Tuned, TunedForm, TuningKeys, UncertaintyKeys,
};

use derived::{auto_direction, derived_ranges, derived_samples, shield_bound};
pub use error::{Error, KeyError, Reason, Result, shown};
pub use form::FormChoice;
use pid_core::{Gains, OutputLimits, ParamRange, ParamRanges};
pub use reference::{Reference, optimum};
use sim::stability::{ClosedLoop, GridSpec, Robustness};
use sim::{
    Benchmark, Case, Derivation, Direction, LoopSetup, Noise, PlantModel, Simulator, StepTest,
    SwitchRule, derive_baseline,
};
use supervisor_core::{Divergence, MIN_RULE_EPISODE_LEN};

/// Every table of a loop file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoopFile {
    /// `[plant]`; `None`: the paper's.
    pub plant: Option<PlantSpec>,
    /// `[[plant.alternatives]]` and `[plant.uncertainty]`.
    pub plant_set: ModelSetKeys,
    /// `[loop]`.
    pub control: LoopKeys,
    /// `[controller]`.
    pub controller: ControllerKeys,
    /// `[objective]`.
    pub objective: ObjectiveKeys,
    /// `[baseline]`.
    pub baseline: Option<BaselineKeys>,
    /// `[ranges]`.
    pub ranges: Option<RangesKeys>,
    /// `[supervisor]`.
    pub supervisor: SupervisorKeys,
    /// `[tuning]`.
    pub tuning: TuningKeys,
    /// A command-line override of the plant's low-frequency gain
    /// ([`PlantModel::with_gain`]).
    pub plant_gain: Option<f64>,
    /// Seed of the measurement noise (the run's seed in `tune`).
    pub noise_seed: u64,
}

/// Fewest samples of an episode.
pub const MIN_SAMPLES: u32 = 10;
/// Most samples of an episode.
pub const MAX_SAMPLES: u32 = 10_000_000;

/// The largest `|r|`: an episode's errors reach `r` and its squares must
/// stay far below `f32::MAX` (an episode of `r = 1e38` reported MSE 0).
pub const MAX_SETPOINT: f32 = 1e15;

/// Longest dead time of a loop with `[plant]`, in samples: the exact
/// stability test (the companion matrix's eigenvalues, of order plant +
/// delay + 2) costs the cube of it, for every gain set a tuner proposes.
pub const MAX_DELAY_SAMPLES: u32 = 256;

/// The load step of [`LoopDefinition::load_response`], as a fraction of
/// the output range (#30: 10 % by default).
pub const LOAD_FRACTION: f32 = 0.1;

/// How a gain set rejects a load step at the plant input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadResponse {
    /// The step, in output units (negative: against a direct-acting loop's
    /// output).
    pub magnitude: f32,
    /// `Σ |e_n| Δt` over the episode after the step.
    pub iae: f64,
    /// `Σ e_n Δt` over it.
    pub integrated_error: f64,
}

/// Where the baseline came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BaselineOrigin {
    /// The paper's.
    Paper,
    /// `[baseline]` of the file.
    Given,
    /// Derived from the plant.
    Derived(Derivation),
}

/// A loop with every setting resolved and checked: what every subcommand
/// runs.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopDefinition {
    /// Whether this is the paper's loop (no `[plant]`).
    pub paper: bool,
    /// The tuned parameters.
    pub case: Case,
    /// The simulated loop; its benchmark is resolved to a number.
    pub setup: LoopSetup,
    /// The tuning ranges.
    pub ranges: ParamRanges,
    /// The map's and the optimum's grid.
    pub grid: GridSpec,
    /// What every gain set a tuner runs must meet; inactive for the paper's
    /// loop unless `[tuning]` asks.
    pub robustness: Robustness,
    /// Where the baseline came from.
    pub baseline_origin: BaselineOrigin,
    /// Spectral radius of the baseline's sampled closed loop.
    pub baseline_spectral_radius: f64,
    /// The baseline's own episode MSE (supervisor off).
    pub baseline_mse: f32,
    /// The shield checks proposals on the model identified from the
    /// baseline episode instead of the loop's own (`[tuning] shield_model`).
    pub shield_on_identified: bool,
    /// `[objective]` with a load weight: the episode is the setpoint step
    /// and then a load step, and its cost weighs both; `None`: the
    /// setpoint step alone.
    pub objective: Option<Objective>,
    /// `[objective] effort`: the controller's noise amplification in every
    /// episode's cost; `None`: not weighed.
    pub effort: Option<EffortObjective>,
    /// The parts of `[controller]` that are `"tuned"`: the episodes run
    /// their plain values, [`Self::tune_form`] chooses them for the final
    /// gains.
    pub tuned_form: TunedForm,
    /// Whether `R_bmk` was given (`[supervisor] r_bmk`) rather than a
    /// multiple of the baseline's cost.
    pub benchmark_given: bool,
    /// `[loop] rest`, `[u, y]` at rest in the device's own units (zero when
    /// absent): a device of protocol 4 that reports absolute measurements
    /// runs the loop on `y − y_rest` and applies `u_rest + u` (docs/WIRE.md,
    /// "The operating point"). The loop itself runs in deviations.
    pub rest: [f64; 2],
}

/// An episode that holds a load step beside the setpoint step
/// (`[objective] load`): `T` samples of the step from rest, then a step `d`
/// of [`LOAD_FRACTION`] of the output range at the plant input, `T` samples
/// more — the episode every tuner, the supervisor, the shield and the
/// optimum see. Its cost weighs the load part's squared errors by `β =
/// (load/setpoint)·MSE_step,b/MSE_load,b`, the baseline's two parts' own
/// costs, so that for every gain set it is
/// `½·MSE_step,b·(MSE_step/MSE_step,b + (load/setpoint)·MSE_load/MSE_load,b)`:
/// each part normalised by the baseline's, the weights meaning the same on
/// every plant, saturating or not (SEMANTICS §4).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Objective {
    /// Weight of the setpoint step's cost.
    pub setpoint: f64,
    /// Weight of the load step's cost.
    pub load: f64,
    /// `T` of the step alone; the episode is `2T`.
    pub step_samples: u32,
    /// `d`, in output units, at sample `T`.
    pub load_step: f32,
    /// `d` as a fraction of the output range.
    pub load_fraction: f64,
    /// `β`, the weight of each squared error of the load part in the
    /// episode's cost.
    pub load_part_weight: f32,
    /// The baseline's MSE of the step alone.
    pub baseline_step_mse: f64,
    /// The baseline's MSE over the load part.
    pub baseline_load_mse: f64,
}

impl Objective {
    /// What the objective chose, one line.
    pub fn describe(&self) -> String {
        format!(
            "objective: setpoint {} and load {}: a load step of {:.4} ({:.1} % of the output range) at sample {} of a {}-sample episode, its squared errors weighed {:.4} so that the baseline's load part costs {} times its step part",
            self.setpoint,
            self.load,
            self.load_step,
            100.0 * self.load_fraction,
            self.step_samples,
            2 * u64::from(self.step_samples),
            self.load_part_weight,
            self.load / self.setpoint
        )
    }
}

/// The effort part of every episode's cost (`[objective] effort`): the
/// explored gains' noise gain `NG` (the RMS of `u` per unit RMS of white
/// measurement noise on `y`, on the loop's model) squared, weighed by `γ =
/// (effort/setpoint)·c_b/NG_b²`, `c_b` the baseline's step part of the
/// episode's cost (`MSE_step,b`, or `½·MSE_step,b` in an episode that holds
/// the load step too) and `NG_b` its noise gain, so that the baseline's
/// effort part costs `effort/setpoint` times its step part on every plant
/// (SEMANTICS §4). `NG²` is counted up to [`EFFORT_CAP`] times the
/// baseline's: an unstable loop costs that much.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct EffortObjective {
    /// Weight of the setpoint step's cost.
    pub setpoint: f64,
    /// Weight of the effort part.
    pub effort: f64,
    /// The baseline's noise gain `NG_b`.
    pub baseline_noise_gain: f64,
    /// The baseline's step part of the cost, `c_b`.
    pub baseline_step_part: f64,
    /// `γ`, the weight of `NG²` in the cost.
    pub noise_power_weight: f32,
    /// The largest `NG²` counted.
    pub noise_power_cap: f32,
}

/// The largest noise power (`NG²`) the effort part counts, as a multiple
/// of the baseline's.
pub const EFFORT_CAP: f64 = 100.0;

impl EffortObjective {
    /// What the objective chose, one line.
    pub fn describe(&self) -> String {
        format!(
            "objective: effort {}: the explored gains' noise gain squared weighed {:.4e} so that the baseline's (noise gain {:.4}) costs {} times its step part ({:.4}), counted up to {} times the baseline's",
            self.effort,
            self.noise_power_weight,
            self.baseline_noise_gain,
            self.effort / self.setpoint,
            self.baseline_step_part,
            EFFORT_CAP
        )
    }
}

impl LoopDefinition {
    /// The loop without its effort part: the episode's own cost, what the
    /// supervisor watches.
    pub fn without_effort(&self) -> Self {
        let mut plain = self.clone();
        plain.setup.effort = None;
        plain.effort = None;
        plain
    }

    /// The loop with the controller's form fixed at `settings` (the form
    /// [`Self::tune_form`] chose): the same loop and objective — its
    /// weights keep their normalisation, so that a gain set costs what the
    /// choice saw — with the baseline's cost, `R_bmk` (a multiple of it
    /// keeps its ratio; a given one stays) and the rule under that form.
    ///
    /// # Errors
    /// [`Error::Key`] when the baseline, the supervisor's fallback, is
    /// unstable under the form; [`Error::Setup`].
    pub fn with_form(&self, settings: pid_core::ControllerSettings) -> Result<Self> {
        let mut deployed = self.clone();
        deployed.setup.controller = settings;
        deployed.tuned_form = TunedForm::default();
        let baseline = self.setup.baseline;
        let rho = deployed
            .simulator()?
            .closed_loop()
            .worst_spectral_radius(baseline);
        if rho >= 1.0 {
            return Err(KeyError::at_odds(
                "controller.derivative_filter",
                format!(
                    "= {} s makes the baseline unstable (spectral radius {rho:.4})",
                    settings.derivative_filter
                ),
            )
            .into());
        }
        deployed.baseline_spectral_radius = rho;
        let cost = |d: &Self| -> Result<f64> {
            let plain = d.without_effort().evaluation();
            Ok(f64::from(
                Simulator::new(plain.setup)?
                    .unsupervised_outcome(baseline)
                    .record
                    .running_reward,
            ))
        };
        let baseline_mse = cost(&deployed)?;
        if !self.benchmark_given {
            let scale = baseline_mse / f64::from(self.baseline_mse);
            deployed.setup.benchmark =
                Benchmark::Fixed((f64::from(self.benchmark_mse()) * scale) as f32);
        }
        deployed.baseline_mse = baseline_mse as f32;
        if deployed.objective.is_some() {
            let step_mse = cost(&deployed.step_only())?;
            if let Some(o) = &mut deployed.objective {
                o.baseline_step_mse = step_mse;
            }
        }
        Ok(deployed)
    }

    /// `R_bmk` in force.
    pub fn benchmark_mse(&self) -> f32 {
        match self.setup.benchmark {
            Benchmark::Fixed(value) => value,
            Benchmark::BaselineTimes(factor) => factor * self.baseline_mse,
        }
    }

    /// The simulator of this loop.
    ///
    /// # Errors
    /// [`Error::Setup`] (not for a resolved loop, whose setup was built once).
    pub fn simulator(&self) -> Result<Simulator> {
        Ok(Simulator::new(self.setup.clone())?)
    }

    /// The loop without measurement noise: what maps, optima and
    /// evaluations run.
    pub fn noise_free(&self) -> Self {
        Self {
            setup: LoopSetup {
                noise: None,
                ..self.setup.clone()
            },
            ..self.clone()
        }
    }

    /// This loop around another plant `model` (e.g. one identified from
    /// an episode), noise-free and with this loop's `R_bmk`: the loop a
    /// tuner simulates in place of the plant.
    pub fn with_plant(&self, model: PlantModel) -> Self {
        Self {
            setup: LoopSetup {
                model,
                noise: None,
                benchmark: Benchmark::Fixed(self.benchmark_mse()),
                ..self.setup.clone()
            },
            ..self.clone()
        }
    }

    /// The loop as evaluations run it — maps, optima, rules, comparators:
    /// supervisor off, no measurement noise.
    pub fn evaluation(&self) -> Self {
        Self {
            setup: LoopSetup {
                supervised: false,
                noise: None,
                ..self.setup.clone()
            },
            ..self.clone()
        }
    }

    /// The loop with the setpoint step alone: `self` without
    /// [`Objective`]'s load part and without the effort part (what [`Self::load_response`] and the
    /// reports of a gain set's step cost run, and the episode an exported
    /// table's supervisor watches in firmware, which applies no load step
    /// and weighs no error). Its `R_bmk` is the loop's scaled by the
    /// baseline's step cost over its weighted episode's, so that the
    /// baseline sits at the same fraction of `R_bmk` in both episodes;
    /// `T` is the step's.
    pub fn step_only(&self) -> Self {
        match self.objective {
            None => self.without_effort(),
            Some(o) => {
                let mut step = self.without_effort();
                step.setup.test.samples = o.step_samples;
                step.setup.disturbance = None;
                let scale = o.baseline_step_mse / f64::from(self.baseline_mse);
                step.setup.benchmark =
                    Benchmark::Fixed((f64::from(self.benchmark_mse()) * scale) as f32);
                step.baseline_mse = o.baseline_step_mse as f32;
                step.objective = None;
                step
            }
        }
    }

    /// The load step of [`Self::load_response`], in output units:
    /// [`LOAD_FRACTION`] of the output range, against the output (a
    /// direct-acting loop must raise `u` to hold `y`).
    pub fn load_step(&self) -> f32 {
        unit_load_step(&self.setup)
    }

    /// The step alone, then [`Self::load_step`] at the plant input for
    /// `T` samples more (supervisor off, no noise): the episode of
    /// [`Self::load_response`], whose `y[T..]` it scores.
    ///
    /// # Errors
    /// [`Error::Setup`].
    pub fn load_episode(&self, gains: Gains) -> Result<sim::Episode> {
        let step = self.step_only().evaluation();
        let loaded = with_load_step(&step.setup, self.load_step(), 1.0);
        Ok(Simulator::new(loaded)?.episode(gains))
    }

    /// How `gains` reject a load disturbance: after the setpoint step has
    /// had one episode (`T` samples) to settle, a step of
    /// [`LOAD_FRACTION`] of the output range *against* the output enters
    /// at the plant input, and the loop runs `T` samples more (supervisor
    /// off, no noise). The IAE and the integrated error are over those `T`.
    /// For any controller with integral action that brings `y` back
    /// without saturating, `Σ e_n Δt = d·τI/Kp` exactly: the integral must
    /// move the output by `d`, at `Kp Δt/τI` per unit error and sample.
    ///
    /// # Errors
    /// [`Error::Setup`].
    pub fn load_response(&self, gains: Gains) -> Result<LoadResponse> {
        let samples = self.step_only().setup.test.samples;
        let magnitude = self.load_step();
        let episode = self.load_episode(gains)?;
        let r = f64::from(self.setup.test.setpoint);
        let dt = self.setup.sample_time;
        let errors = episode.y[samples as usize..]
            .iter()
            .map(|&y| r - f64::from(y));
        let (iae, integrated) = errors.fold((0.0, 0.0), |(a, i), e| (a + e.abs() * dt, i + e * dt));
        Ok(LoadResponse {
            magnitude,
            iae,
            integrated_error: integrated,
        })
    }

    /// The exact closed loop the controller runs.
    ///
    /// # Errors
    /// [`Error::Setup`].
    pub fn closed_loop(&self) -> Result<ClosedLoop> {
        Ok(self.simulator()?.closed_loop())
    }

    /// One line naming the plant and the loop's settings.
    pub fn describe(&self) -> String {
        let s = &self.setup;
        format!(
            "plant {}, Δt = {} s, r = {}, T = {}, u ∈ [{}, {}]{}",
            describe_model(&s.model),
            s.sample_time,
            s.test.setpoint,
            s.test.samples,
            s.limits.min(),
            s.limits.max(),
            if s.direction == Direction::Reverse {
                ", reverse acting"
            } else {
                ""
            }
        )
    }
}

/// Refuses a step the actuator cannot hold: a plant of finite static gain
/// settles at `y = r` only with `u = r/G(0)`, which must lie within the
/// output limits (else no gains reach the setpoint, and every tuner
/// "converges" on an episode in which `y` never gets there). A plant with
/// an integrator holds any `y` at `u = 0`, which the limits must hold.
/// `tune` refuses such a loop (`pidtune`'s `check_trainable`);
/// `simulate` still runs it, to show what it does.
///
/// # Errors
/// [`Error::CannotHoldSetpoint`] naming the input needed and the limits.
pub fn check_holds_setpoint(model: &PlantModel, setpoint: f32, limits: OutputLimits) -> Result<()> {
    let (needed, why) = if model.integrators() > 0 {
        (0.0, "u = 0 (the plant integrates)".to_string())
    } else {
        let gain = model.static_gain();
        let u = f64::from(setpoint) / gain;
        (
            u,
            format!(
                "u = r/G(0) = {} (r = {setpoint}, G(0) = {})",
                round(u),
                round(gain)
            ),
        )
    };
    let (lo, hi) = (f64::from(limits.min()), f64::from(limits.max()));
    if needed.is_finite() && (lo..=hi).contains(&needed) {
        return Ok(());
    }
    Err(Error::CannotHoldSetpoint { need: why, lo, hi })
}

/// `v` to 6 significant digits for a message.
fn round(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (5 - v.abs().log10().floor() as i32).max(0) as usize;
    let text = format!("{v:.digits$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

/// Refuses `gains` the loop's controller cannot run: valid gains whose
/// discrete coefficients overflow (`Kp·τD/Δt` or `Kp·Δt/τI` beyond f32),
/// which the simulator would replace by the baseline.
///
/// # Errors
/// [`Error::GainsDoNotFit`] naming the gains and the coefficient.
pub fn check_gains_fit(setup: &LoopSetup, gains: Gains) -> Result<()> {
    let config = pid_core::PidConfig::new(setup.limits, setup.sample_time as f32)?;
    pid_core::Pid::new(&config, gains).map(|_| ()).map_err(|e| {
        let why = match e {
            pid_core::ConfigError::NonFinite(pid_core::Param::Ti) => "Kp·Δt/τI overflows f32",
            pid_core::ConfigError::NonFinite(pid_core::Param::Td) => "Kp·τD/Δt overflows f32",
            _ => "the controller refuses them",
        };
        Error::GainsDoNotFit {
            gains,
            sample_time: setup.sample_time,
            why,
        }
    })
}

/// Every gain set of `ranges` must fit the controller ([`check_gains_fit`]),
/// or a tuner's proposal there would run the baseline in its place while its
/// row names the proposal. The corners of largest `Kp·τD/Δt` and `Kp·Δt/τI`
/// decide; with `τI` from 0, the smallest positive `τI` the action map
/// reaches stands for it.
fn check_ranges_fit(ranges: &ParamRanges, setup: &LoopSetup) -> Result<()> {
    let (kp, ti, td) = (ranges.kp.max, ranges.ti, ranges.td.max);
    let shortest_ti = if ti.min > 0.0 {
        ti.min
    } else {
        ti.max * f32::EPSILON
    };
    for (ti, td) in [(ti.max, td), (shortest_ti, 0.0)] {
        check_gains_fit(setup, Gains::new(kp, ti, td)?)
            .map_err(|e| Error::RangesDoNotFit(Box::new(e)))?;
    }
    Ok(())
}

/// `num/den e^(−θs)` as text.
pub fn describe_model(model: &PlantModel) -> String {
    let poly = |c: &[f64]| {
        c.iter()
            .map(|v| format!("{v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "[{}]/[{}] e^(−{}s)",
        poly(model.numerator()),
        poly(model.denominator()),
        model.dead_time()
    )
}

impl LoopFile {
    /// Resolves the file for `case`, filling in what it leaves out: the
    /// paper's settings without `[plant]`, settings derived from the plant
    /// with it. Every check runs here, before any episode.
    ///
    /// ```
    /// use loop_file::{LoopFile, PlantSpec, LoopKeys};
    /// let file = LoopFile {
    ///     plant: Some(PlantSpec::Fopdt { gain: 2.0, time_constant: 10.0, dead_time: 3.0 }),
    ///     control: LoopKeys { sample_time: Some(0.5), setpoint: Some(50.0),
    ///         u_limits: Some([0.0, 100.0]), ..LoopKeys::default() },
    ///     ..LoopFile::default()
    /// };
    /// let resolved = file.resolve(sim::Case::Two)?;
    /// assert!(resolved.baseline_spectral_radius < 1.0);
    /// assert!(resolved.ranges.contains(&resolved.setup.baseline));
    /// # Ok::<(), loop_file::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error`] naming the key that is wrong.
    pub fn resolve(&self, case: Case) -> Result<LoopDefinition> {
        if !self.plant_set.is_empty() {
            if self.plant.is_none() {
                let key = if self.plant_set.alternatives.is_empty() {
                    "plant.uncertainty"
                } else {
                    "plant.alternatives"
                };
                return Err(KeyError::at_odds(key, "needs a [plant]").into());
            }
            if self.plant_gain.is_some() {
                return Err(KeyError::at_odds(
                    "--plant-gain",
                    "replaces [plant]'s gain alone: with a model set, edit the file",
                )
                .into());
            }
        }
        let with_gain = |model: PlantModel| match self.plant_gain {
            Some(gain) => model.with_gain(gain),
            None => Ok(model),
        };
        match &self.plant {
            None => self.resolve_paper(case, with_gain(PlantModel::paper())?),
            Some(spec) => self.resolve_derived(case, with_gain(spec.model()?)?),
        }
    }

    fn resolve_paper(&self, case: Case, model: PlantModel) -> Result<LoopDefinition> {
        let paper = LoopSetup {
            model,
            ..LoopSetup::paper(case)
        };
        let baseline = match self.baseline {
            Some(b) => {
                Gains::new(b.kp, b.ti, b.td).map_err(|e| KeyError::malformed("baseline", e))?
            }
            None => paper.baseline,
        };
        let origin = if self.baseline.is_some() {
            BaselineOrigin::Given
        } else {
            BaselineOrigin::Paper
        };
        let test = StepTest {
            setpoint: self.control.setpoint.unwrap_or(paper.test.setpoint),
            samples: self.control.samples.unwrap_or(paper.test.samples),
        };
        let ranges = match self.ranges {
            Some(r) => ranges_from(r)?,
            None => sim::PAPER_RANGES,
        };
        let grid = if self.ranges.is_some() {
            GridSpec::divided(ranges, GRID_DIVISIONS)
        } else {
            GridSpec::paper()
        };
        let setup = LoopSetup {
            sample_time: self.control.sample_time.unwrap_or(paper.sample_time),
            test,
            limits: self.limits()?.unwrap_or(paper.limits),
            direction: self.direction(&paper.model)?.unwrap_or(Direction::Direct),
            baseline,
            ..paper
        };
        check_delay(&setup.model, setup.sample_time)?;
        self.finish(case, setup, ranges, grid, origin, true)
    }

    fn resolve_derived(&self, case: Case, model: PlantModel) -> Result<LoopDefinition> {
        let sample_time = self.control.sample_time.ok_or_else(|| {
            KeyError::new("loop.sample_time", Reason::Required { with: "[plant]" })
        })?;
        let setpoint = self
            .control
            .setpoint
            .ok_or_else(|| KeyError::new("loop.setpoint", Reason::Required { with: "[plant]" }))?;
        let limits = self
            .limits()?
            .ok_or_else(|| KeyError::new("loop.u_limits", Reason::Required { with: "[plant]" }))?;
        // Discretise first: a bad Δt or dead time is named before anything runs.
        model.discretize(sample_time)?;
        check_delay(&model, sample_time)?;
        let direction = self.direction(&model)?;
        let (baseline, origin, direction) = match self.baseline {
            Some(b) => {
                let gains =
                    Gains::new(b.kp, b.ti, b.td).map_err(|e| KeyError::malformed("baseline", e))?;
                let direction = direction.unwrap_or(auto_direction(&model));
                (gains, BaselineOrigin::Given, direction)
            }
            None => {
                let derivation = derive_baseline(&model, sample_time, direction)?;
                (
                    derivation.gains,
                    BaselineOrigin::Derived(derivation),
                    derivation.direction,
                )
            }
        };
        let ranges = match self.ranges {
            Some(r) => ranges_from(r)?,
            None => derived_ranges(baseline, case),
        };
        let samples = match self.control.samples {
            Some(n) => n,
            None => derived_samples(&model, sample_time),
        };
        let model_set = self.model_set(sample_time)?;
        let setup = LoopSetup {
            model,
            model_set,
            sample_time,
            test: StepTest { setpoint, samples },
            limits,
            direction,
            baseline,
            benchmark: Benchmark::BaselineTimes(DEFAULT_R_BMK_FACTOR),
            lambda: 1.0,
            supervised: true,
            noise: None,
            disturbance: None,
            rule: SwitchRule::Paper,
            bumpless_switch: false,
            controller: pid_core::ControllerSettings::PLAIN,
            effort: None,
        };
        let grid = GridSpec::divided(ranges, GRID_DIVISIONS);
        self.finish(case, setup, ranges, grid, origin, false)
    }

    /// The plants of `[[plant.alternatives]]` and of `[plant.uncertainty]`'s
    /// box, each checked as `[plant]` is.
    fn model_set(&self, sample_time: f64) -> Result<Vec<PlantModel>> {
        let Some(spec) = &self.plant else {
            return Ok(Vec::new());
        };
        let mut specs: Vec<(String, PlantSpec)> = self
            .plant_set
            .alternatives
            .iter()
            .enumerate()
            .map(|(k, s)| (format!("plant.alternatives[{k}]"), s.clone()))
            .collect();
        if let Some(box_keys) = &self.plant_set.uncertainty {
            specs.extend(
                box_keys
                    .plants(spec)?
                    .into_iter()
                    .map(|s| ("plant.uncertainty".to_string(), s)),
            );
        }
        specs
            .into_iter()
            .map(|(key, s)| {
                let model = s
                    .model()
                    .and_then(|m| {
                        m.discretize(sample_time)?;
                        check_delay(&m, sample_time)?;
                        Ok(m)
                    })
                    .map_err(|e| KeyError::malformed(key, e))?;
                Ok(model)
            })
            .collect()
    }

    /// The checks and settings both kinds of loop share.
    fn finish(
        &self,
        case: Case,
        mut setup: LoopSetup,
        ranges: ParamRanges,
        grid: GridSpec,
        baseline_origin: BaselineOrigin,
        paper: bool,
    ) -> Result<LoopDefinition> {
        let t = setup.test;
        if !(t.setpoint.is_finite() && t.setpoint != 0.0) {
            // 1e300 reads as an infinite f32: the limit is named, not just
            // finiteness.
            return Err(KeyError::limit(
                "loop.setpoint",
                format!("be a number within ±{MAX_SETPOINT:e}, not 0"),
            )
            .into());
        }
        if t.setpoint.abs() > MAX_SETPOINT {
            return Err(KeyError::limit_because(
                "loop.setpoint",
                format!("lie within ±{MAX_SETPOINT:e}"),
                "the episode's squared errors must stay finite in f32",
            )
            .into());
        }
        if !(MIN_SAMPLES..=MAX_SAMPLES).contains(&t.samples) {
            return Err(KeyError::limit_because(
                "loop.samples",
                format!("lie in {MIN_SAMPLES}..={MAX_SAMPLES}"),
                "the RL state samples every T/10",
            )
            .into());
        }
        if !ranges.contains(&setup.baseline) {
            return Err(Error::BaselineOutsideRanges(setup.baseline));
        }
        if case == Case::One {
            let coupled = |ti: f32| 2.0 * ti / 3.0;
            if !(ranges.td.contains(coupled(ranges.ti.min))
                && ranges.td.contains(coupled(ranges.ti.max)))
            {
                return Err(KeyError::limit_because(
                    "ranges.td",
                    "hold 2τI/3 for every τI of ranges.ti",
                    "case 1 couples them",
                )
                .into());
            }
        }
        check_ranges_fit(&ranges, &setup)?;
        setup.controller = self.controller.settings()?;
        let s = &self.supervisor;
        if let Some(lambda) = s.lambda {
            setup.lambda = lambda;
        }
        if !(setup.lambda.is_finite() && setup.lambda >= 1.0) {
            return Err(KeyError::limit("supervisor.lambda", "be ≥ 1").into());
        }
        if let Some(enabled) = s.enabled {
            setup.supervised = enabled;
        }
        if let Some(bumpless) = s.bumpless {
            setup.bumpless_switch = bumpless;
        }
        if let Some(rule) = &s.rule {
            setup.rule = rule
                .parse()
                .map_err(|e| KeyError::malformed("supervisor.rule", e))?;
        }
        let tuned = s.divergence_rises.is_some()
            || s.divergence_decay.is_some()
            || s.divergence_floor.is_some();
        if tuned {
            if setup.rule.divergence().is_none() {
                return Err(KeyError::at_odds(
                    "supervisor.divergence_*",
                    "set the divergence detector: they need rule = \"divergence\" or \"combined\"",
                )
                .into());
            }
            let default = Divergence::DEFAULT;
            let divergence = Divergence::new(
                s.divergence_rises.unwrap_or(default.rises()),
                s.divergence_decay.unwrap_or(default.decay()),
                s.divergence_floor.unwrap_or(default.floor()),
            )
            .map_err(|e| KeyError::malformed("supervisor.divergence_*", e))?;
            setup.rule = setup.rule.with_divergence(divergence);
        }
        if setup.rule != SwitchRule::Paper && t.samples < MIN_RULE_EPISODE_LEN {
            return Err(KeyError::at_odds(
                "supervisor.rule",
                format!(
                    "= '{}' needs loop.samples ≥ {MIN_RULE_EPISODE_LEN} (two per segment)",
                    setup.rule
                ),
            )
            .into());
        }
        let given = |v: f32| v.is_finite() && v > 0.0;
        match (s.r_bmk, s.r_bmk_factor) {
            (Some(_), Some(_)) => {
                return Err(KeyError::new(
                    "supervisor.r_bmk",
                    Reason::Excludes {
                        other: "supervisor.r_bmk_factor",
                    },
                )
                .into());
            }
            (Some(v), None) if !given(v) => {
                return Err(KeyError::limit("supervisor.r_bmk", "be > 0").into());
            }
            (None, Some(f)) if !(f.is_finite() && f >= 1.0) => {
                return Err(KeyError::limit("supervisor.r_bmk_factor", "be ≥ 1").into());
            }
            (Some(v), None) => setup.benchmark = Benchmark::Fixed(v),
            (None, Some(f)) => setup.benchmark = Benchmark::BaselineTimes(f),
            (None, None) => {}
        }
        // Everything the loop is judged by is noise-free: the baseline's
        // cost, R_bmk as a multiple of it (fixed here, so that a noisy
        // simulator does not measure it again), the spectral radius.
        let mut sim = Simulator::new(setup.clone())?;
        // The baseline, the supervisor's fallback, must be stable on every
        // plant of the model set, and under the loop's derivative filter
        // (which the derivation does not see): a derived one is detuned
        // (Kp × 0.8 a step) until it is. (On the nominal plant without a
        // filter the derivation's own baseline is.)
        if matches!(baseline_origin, BaselineOrigin::Derived(_))
            && sim.closed_loop().worst_spectral_radius(setup.baseline) >= 1.0
        {
            let mut gains = setup.baseline;
            for _ in 0..20 {
                gains = Gains::new(0.8 * gains.kp(), gains.ti(), gains.td())?;
                if sim.closed_loop().worst_spectral_radius(gains) < 1.0 {
                    break;
                }
            }
            if sim.closed_loop().worst_spectral_radius(gains) >= 1.0 {
                return Err(Error::NoCertifiedBaseline);
            }
            setup.baseline = gains;
            sim = Simulator::new(setup.clone())?;
        }
        let objective = match self.objective.weights()? {
            None => None,
            Some((w_setpoint, w_load)) => {
                let objective = objective(&setup, &mut sim, w_setpoint, w_load)?;
                setup = with_load_step(&setup, objective.load_step, objective.load_part_weight);
                sim = Simulator::new(setup.clone())?;
                Some(objective)
            }
        };
        // A baseline unstable on the model (set), or with an overflowing
        // episode, is still a loop to simulate and map; `tune` refuses it
        // (`app::tune::check_trainable`).
        let spectral_radius = sim.closed_loop().worst_spectral_radius(setup.baseline);
        let baseline_mse = sim.unsupervised_outcome(setup.baseline).mse();
        if let Benchmark::BaselineTimes(factor) = setup.benchmark {
            // With a model set, the baseline's largest cost over it: the
            // supervisor must not take the baseline's own episode for a
            // failure on a plant the record allows.
            let mut worst = baseline_mse;
            for member in &setup.model_set {
                let on_member = LoopSetup {
                    model: member.clone(),
                    model_set: Vec::new(),
                    ..setup.clone()
                };
                let mse = Simulator::new(on_member)?
                    .unsupervised_outcome(setup.baseline)
                    .mse();
                if mse.is_finite() {
                    worst = worst.max(mse);
                }
            }
            setup.benchmark = Benchmark::Fixed(factor * worst);
        }
        let effort = match self.objective.effort_weight()? {
            None => None,
            Some(w_effort) => {
                let w_setpoint = self.objective.weights_setpoint();
                let step_part =
                    objective.map_or(f64::from(baseline_mse), |o| 0.5 * o.baseline_step_mse);
                let effort =
                    effort_objective(&sim, setup.baseline, w_setpoint, w_effort, step_part)?;
                setup.effort = Some(sim::Effort {
                    weight: effort.noise_power_weight,
                    cap: effort.noise_power_cap,
                });
                Some(effort)
            }
        };
        setup.noise = self.noise()?;
        if self
            .control
            .rest
            .is_some_and(|r| !r.iter().all(|v| v.is_finite()))
        {
            return Err(KeyError::limit("loop.rest", "hold two finite numbers, [u, y]").into());
        }
        let robustness = self.robustness(paper, setup.test.samples, spectral_radius)?;
        Ok(LoopDefinition {
            paper,
            case,
            setup,
            ranges,
            grid,
            robustness,
            baseline_origin,
            baseline_spectral_radius: spectral_radius,
            baseline_mse,
            shield_on_identified: self.shield_on_identified()?,
            objective,
            effort,
            tuned_form: self.controller.tuned(),
            benchmark_given: self.supervisor.r_bmk.is_some(),
            rest: self.control.rest.unwrap_or([0.0, 0.0]),
        })
    }

    fn noise(&self) -> Result<Option<Noise>> {
        match self.control.noise_std {
            None => Ok(None),
            Some(v) if v.is_finite() && v >= 0.0 => Ok((v > 0.0).then_some(Noise {
                std_dev: v,
                seed: self.noise_seed,
            })),
            Some(_) => Err(KeyError::limit("loop.noise_std", "be finite and ≥ 0").into()),
        }
    }

    fn shield_on_identified(&self) -> Result<bool> {
        match self.tuning.shield_model.as_deref() {
            None | Some("given") => Ok(false),
            Some("identified") => Ok(true),
            Some(other) => Err(KeyError::new(
                "tuning.shield_model",
                Reason::Unknown {
                    value: other.to_string(),
                    accepted: "given or identified",
                },
            )
            .into()),
        }
    }

    fn robustness(&self, paper: bool, samples: u32, baseline_rho: f64) -> Result<Robustness> {
        let t = &self.tuning;
        let max_spectral_radius = shield_bound(t, paper, samples, baseline_rho)?;
        let max_ms = match t.max_ms {
            Some(v) if v.is_infinite() && v > 0.0 => None,
            Some(v) if v.is_finite() && v > 1.0 => Some(v),
            Some(_) => {
                return Err(KeyError::limit("tuning.max_ms", "be > 1 (or inf for none)").into());
            }
            None if paper => None,
            None => Some(DEFAULT_MAX_MS),
        };
        if t.min_phase_margin
            .is_some_and(|v| !(v.is_finite() && (0.0..180.0).contains(&v)))
        {
            return Err(
                KeyError::limit("tuning.min_phase_margin", "lie in [0, 180) degrees").into(),
            );
        }
        if t.min_gain_margin
            .is_some_and(|v| !(v.is_finite() && v >= 0.0))
        {
            return Err(KeyError::limit("tuning.min_gain_margin", "be ≥ 0 dB").into());
        }
        Ok(Robustness {
            max_spectral_radius,
            max_ms,
            min_phase_margin_deg: t.min_phase_margin,
            min_gain_margin_db: t.min_gain_margin,
        })
    }

    fn limits(&self) -> Result<Option<OutputLimits>> {
        self.control
            .u_limits
            .map(|[lo, hi]| {
                OutputLimits::new(lo, hi)
                    .map_err(|e| KeyError::malformed("loop.u_limits", e).into())
            })
            .transpose()
    }

    fn direction(&self, model: &PlantModel) -> Result<Option<Direction>> {
        Ok(match self.control.direction.unwrap_or_default() {
            DirectionSpec::Auto if model.is_open_loop_stable() => Some(auto_direction(model)),
            // An unstable plant's static gain does not say which action
            // stabilises it: the baseline search tries both.
            DirectionSpec::Auto => None,
            DirectionSpec::Direct => Some(Direction::Direct),
            DirectionSpec::Reverse => Some(Direction::Reverse),
        })
    }
}

/// Refuses a dead time of more than [`MAX_DELAY_SAMPLES`] samples at
/// `sample_time`, on the paper's plant as on a given one.
fn check_delay(model: &PlantModel, sample_time: f64) -> Result<()> {
    let delay = (model.dead_time() / sample_time).ceil();
    if delay > f64::from(MAX_DELAY_SAMPLES) {
        return Err(Error::DeadTimeTooLong(delay));
    }
    Ok(())
}

fn ranges_from(r: RangesKeys) -> Result<ParamRanges> {
    let range = |key: &str, [min, max]: [f32; 2]| {
        if min.is_finite() && max.is_finite() && 0.0 <= min && min < max {
            Ok(ParamRange { min, max })
        } else {
            Err(KeyError::limit(
                format!("ranges.{key}"),
                "be [min, max] with 0 ≤ min < max",
            ))
        }
    };
    Ok(ParamRanges {
        kp: range("kp", r.kp)?,
        ti: range("ti", r.ti)?,
        td: range("td", r.td)?,
    })
}

/// The [`Objective`] of `setup`'s step loop (`sim` runs it) with weights
/// `w_setpoint` and `w_load`: the baseline's cost of the step alone and of
/// a load step of [`LOAD_FRACTION`] of the range after it, and the weight
/// `β` of the load part's squared errors that makes the two parts weigh
/// `w_load : w_setpoint`.
fn objective(
    setup: &LoopSetup,
    sim: &mut Simulator,
    w_setpoint: f64,
    w_load: f64,
) -> Result<Objective> {
    let samples = setup.test.samples;
    if u64::from(samples) * 2 > u64::from(MAX_SAMPLES) {
        return Err(KeyError::at_odds(
            "objective.load",
            format!(
                "doubles the episode: loop.samples must be ≤ {}",
                MAX_SAMPLES / 2
            ),
        )
        .into());
    }
    let baseline = setup.baseline;
    let step_mse = f64::from(sim.unsupervised_outcome(baseline).mse());
    let range = setup.limits.max() - setup.limits.min();
    let load_step = unit_load_step(setup);
    let loaded = LoopSetup {
        supervised: false,
        noise: None,
        ..with_load_step(setup, load_step, 1.0)
    };
    let episode = Simulator::new(loaded)?.episode(baseline);
    let y = episode.y;
    let r = f64::from(setup.test.setpoint);
    let load_mse = y[samples as usize..]
        .iter()
        .map(|&v| (r - f64::from(v)).powi(2))
        .sum::<f64>()
        / f64::from(samples);
    if !(step_mse.is_finite() && step_mse > 0.0 && load_mse.is_finite() && load_mse > 0.0) {
        return Err(KeyError::at_odds(
            "objective.load",
            format!(
                "needs a baseline whose step and load step both cost something finite (MSE {step_mse:.3e} and {load_mse:.3e})"
            ),
        )
        .into());
    }
    let weight = (w_load / w_setpoint * step_mse / load_mse) as f32;
    if !(weight.is_finite() && weight > 0.0) {
        return Err(KeyError::at_odds(
            "objective.load",
            format!(
                "= {w_load} weighs the load part's squared errors by {weight:.3e} (the baseline's step costs {step_mse:.3e}, its load part {load_mse:.3e}): not a finite weight above 0"
            ),
        )
        .into());
    }
    // The controller must be able to cancel the step: from the output that
    // holds the setpoint (the baseline's, settled, before the load), the
    // limit it moves towards must lie beyond `d`. A step it cannot cancel
    // saturates the loop and no gain set rejects it: the weight would mean
    // nothing.
    let settled = episode
        .u
        .get((samples as usize).saturating_sub(1))
        .copied()
        .unwrap_or(0.0);
    let headroom = if load_step < 0.0 {
        setup.limits.max() - settled
    } else {
        settled - setup.limits.min()
    };
    if load_step.abs() >= 0.9 * headroom {
        return Err(KeyError::at_odds(
            "objective.load",
            format!(
                "needs a load step of {load_step:.4} ({:.0} % of the output range), but the output that holds the setpoint ({settled:.4}) is only {headroom:.4} from its limit: no gain set could reject it; widen loop.u_limits",
                100.0 * LOAD_FRACTION
            ),
        )
        .into());
    }
    Ok(Objective {
        setpoint: w_setpoint,
        load: w_load,
        step_samples: samples,
        load_step,
        load_fraction: f64::from(load_step.abs() / range),
        load_part_weight: weight,
        baseline_step_mse: step_mse,
        baseline_load_mse: load_mse,
    })
}

/// The [`EffortObjective`] of the loop `sim` runs, whose baseline
/// `baseline` has the step part `step_part` of its episode's cost.
fn effort_objective(
    sim: &Simulator,
    baseline: Gains,
    w_setpoint: f64,
    w_effort: f64,
    step_part: f64,
) -> Result<EffortObjective> {
    let noise_gain = sim.closed_loop().noise_gain(baseline);
    if !(noise_gain.is_finite() && noise_gain > 0.0 && step_part.is_finite() && step_part > 0.0) {
        return Err(KeyError::at_odds(
            "objective.effort",
            format!(
                "needs a baseline whose noise gain ({noise_gain:.3e}) and step cost ({step_part:.3e}) are finite and above 0"
            ),
        )
        .into());
    }
    let power = noise_gain * noise_gain;
    let weight = (w_effort / w_setpoint * step_part / power) as f32;
    let cap = (EFFORT_CAP * power) as f32;
    if !(weight.is_finite() && weight > 0.0 && cap.is_finite() && (weight * cap).is_finite()) {
        return Err(KeyError::at_odds(
            "objective.effort",
            format!(
                "= {w_effort} weighs the noise gain squared by {weight:.3e} (the baseline's noise gain {noise_gain:.3e}, its step cost {step_part:.3e}): not a finite weight above 0"
            ),
        )
        .into());
    }
    Ok(EffortObjective {
        setpoint: w_setpoint,
        effort: w_effort,
        baseline_noise_gain: noise_gain,
        baseline_step_part: step_part,
        noise_power_weight: weight,
        noise_power_cap: cap,
    })
}

/// [`LOAD_FRACTION`] of `setup`'s output range, against its output: the
/// load step every load IAE is of.
fn unit_load_step(setup: &LoopSetup) -> f32 {
    let range = setup.limits.max() - setup.limits.min();
    -LOAD_FRACTION * range * setup.direction.sign()
}

/// `setup`'s step episode of `T` samples, then a step `magnitude` at the
/// plant input from sample `T` on, for `T` samples more, the squared errors
/// from then on weighed `weight` in its cost.
fn with_load_step(setup: &LoopSetup, magnitude: f32, weight: f32) -> LoopSetup {
    let samples = setup.test.samples;
    LoopSetup {
        test: StepTest {
            samples: samples.saturating_mul(2),
            ..setup.test
        },
        disturbance: Some(sim::LoadDisturbance {
            start: samples,
            magnitude,
            weight,
        }),
        ..setup.clone()
    }
}
