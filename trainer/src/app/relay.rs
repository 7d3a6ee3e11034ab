//! `pidtune relay`: the relay experiment (`commission-core`) run on the
//! loop's simulated plant, with measurement noise, or on a device, and its
//! `Ku`, `Pu` set beside the exact values of the sampled loop; and the
//! host's side of every relay ([`lock_ultimate`]): the device switches and
//! records, the host reads the records and chooses the next run.

use crate::error::{Error, Result};
use commission_core::{
    Abort, DEFAULT_LISTEN, Listened, Oscillation, PhaseLock, Progress, Relay, RelayConfig,
    RelayResult,
};
use link_core::ExperimentOutcome;
use loop_file::LoopDefinition;
use pid_core::Gains;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;
use runners::link::RunnerSpec;
use runners::{DeviceRunner, LinkTiming};
use serde::Serialize;
use sim::{Direction, Plant};

/// Samples the host's relay keeps: the measured window (two periods) must
/// fit.
pub const RECORD: usize = 16_384;

/// The relay's amplitude as a fraction of the output range, by default.
pub const DEFAULT_AMPLITUDE: f64 = 0.1;

/// What to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelaySettings {
    /// The relay's amplitude (output units); `None`: [`DEFAULT_AMPLITUDE`]
    /// of the output range, less where the limits are nearer.
    pub amplitude: Option<f32>,
    /// Standard deviation of Gaussian noise on the measurement (its units).
    pub noise_std: f32,
    /// Seed of the noise.
    pub seed: u64,
    /// A fixed hysteresis; `None`: measured from the noise while listening.
    pub hysteresis: Option<f32>,
    /// The relay's asymmetry: its runs switch between `bias + (α ± 1)·a`
    /// rather than `bias ± a` (`|α| < 1`; 0: symmetric).
    pub asymmetry: f32,
}

/// What `relay` reports.
#[derive(Clone, Debug, Serialize)]
pub struct RelayReport {
    /// Where the relay ran: measured there.
    pub plant: String,
    /// The output the relay switched around: the input that holds the
    /// step test's setpoint, kept at least the amplitude inside the limits.
    pub bias: f32,
    /// The relay's amplitude.
    pub amplitude: f32,
    /// Why these two.
    pub chosen: String,
    /// The measurement noise's standard deviation added on the model (0 on
    /// a device: its measurements carry their own).
    pub noise_std: f32,
    /// The noise's seed.
    pub seed: u64,
    /// Samples the experiment ran in all: the hold at the bias and every
    /// relay run.
    pub samples: u32,
    /// Why it stopped early, if it did.
    pub aborted: Option<&'static str>,
    /// The relay's result, if the oscillation settled.
    pub measured: Option<Measured>,
    /// The sampled loop's ultimate point under proportional control, from
    /// its exact frequency response (SEMANTICS §7); `None` without a phase
    /// crossover.
    pub exact: Option<UltimatePoint>,
    /// The model's dead time (s), beside the measured apparent one.
    pub model_dead_time: f64,
    /// `100 (measured / exact − 1)` for `Ku` and `Pu`.
    pub ku_error_pct: Option<f64>,
    /// See `ku_error_pct`.
    pub pu_error_pct: Option<f64>,
}

/// The relay's estimate, in the loop's units.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Measured {
    /// `Ku`.
    pub ku: f64,
    /// `Pu` (s).
    pub pu: f64,
    /// Phase of `Y₁/U₁` (degrees): −180 at the ultimate point.
    pub phase_deg: f64,
    /// The operating point the relay switched around.
    pub centre: f32,
    /// The hysteresis in force.
    pub hysteresis: f32,
    /// The measurement's half peak-to-peak over the measured periods.
    pub amplitude: f32,
    /// How far ahead (samples) the last oscillation's switch judged the
    /// measurement, locking its phase to −180°.
    pub lead: f32,
    /// Relay runs measured, each from rest with its own lead.
    pub trials: u8,
    /// The apparent dead time (s): the mean time from a switch of the last
    /// oscillation to the measurement's turn ([`Oscillation`]). A
    /// first-order lag's own; an upper bound on a higher order's.
    pub dead_time: f64,
}

pub use super::identify::UltimatePoint;

/// The exact ultimate point of `definition`'s sampled loop: the gain margin
/// of `Kp = 1` and its phase crossover.
///
/// # Errors
/// The loop cannot be built.
pub fn exact_ultimate_point(definition: &LoopDefinition) -> Result<Option<UltimatePoint>> {
    let margins = definition
        .closed_loop()?
        .margins(Gains::new(1.0, 0.0, 0.0)?);
    Ok(match (margins.gain_margin, margins.phase_crossover) {
        (Some(ku), Some(omega)) if omega > 0.0 => Some(UltimatePoint {
            ku,
            pu: std::f64::consts::TAU / omega,
        }),
        _ => None,
    })
}

/// The bias and amplitude for `definition`: around the input that holds
/// the setpoint (`r/G(0)`, 0 for an integrating plant), as far as the
/// limits allow.
fn bias_and_amplitude(
    definition: &LoopDefinition,
    asked: Option<f32>,
) -> Result<(f32, f32, String)> {
    let setup = &definition.setup;
    let (lo, hi) = (setup.limits.min(), setup.limits.max());
    let model = &setup.model;
    let hold = if model.integrators() > 0 {
        0.0
    } else {
        (f64::from(setup.test.setpoint) / model.static_gain()) as f32
    };
    let room = |bias: f32| (bias - lo).min(hi - bias);
    let (amplitude, why) = match asked {
        Some(a) => (a, "as asked".to_string()),
        None => {
            let range = f64::from(hi - lo) * DEFAULT_AMPLITUDE;
            (
                range as f32,
                format!("{:.0} % of the output range", DEFAULT_AMPLITUDE * 100.0),
            )
        }
    };
    if !(amplitude.is_finite() && amplitude > 0.0) {
        return Err(Error::invalid("--amplitude must be > 0"));
    }
    // Keep the bias at least the amplitude inside the limits; where the
    // range is too narrow, shrink the amplitude (unless it was asked for).
    let bias = hold.clamp(
        lo + amplitude.min(0.5 * (hi - lo)),
        hi - amplitude.min(0.5 * (hi - lo)),
    );
    let amplitude = if asked.is_some() {
        amplitude
    } else {
        amplitude.min(room(bias))
    };
    if !(room(bias) >= amplitude && amplitude > 0.0) {
        return Err(Error::invalid(format!(
            "--amplitude {amplitude}: the relay needs bias ± amplitude within loop.u_limits [{lo}, {hi}]"
        )));
    }
    let chosen = format!(
        "relay around u = {bias} (the input that holds the setpoint {}{}) with amplitude {amplitude} ({why})",
        setup.test.setpoint,
        if bias == hold {
            ""
        } else {
            ", moved inside the limits"
        }
    );
    Ok((bias, amplitude, chosen))
}

/// Where the relay runs.
#[derive(Clone, Debug, PartialEq)]
pub enum RelayOn {
    /// On the loop's model, with `RelaySettings`' noise.
    Model,
    /// On a device over a link (docs/WIRE.md, protocol 6).
    Device(RunnerSpec, LinkTiming),
}

/// One run of a relay configuration: how it ended, the samples it ran, and
/// its record.
#[derive(Clone, Debug, PartialEq)]
pub struct RelayRecord {
    /// `Err` with the reason when it stopped early.
    pub ended: std::result::Result<(), Abort>,
    /// Samples it ran.
    pub ran: u32,
    /// The recorded measurements, oldest first.
    pub y: Vec<f32>,
    /// The recorded outputs.
    pub u: Vec<f32>,
}

/// What runs a relay configuration: the loop's model, or a device.
pub trait RunsRelay {
    /// The samples it can record of one run.
    fn capacity(&self) -> u32;
    /// Runs `relay` from the process's start condition.
    ///
    /// # Errors
    /// The link's, or a configuration the device refuses.
    fn run(&mut self, relay: RelayConfig) -> Result<RelayRecord>;
}

impl RunsRelay for runners::DeviceRunner {
    fn capacity(&self) -> u32 {
        self.hello().max_samples
    }

    fn run(&mut self, relay: RelayConfig) -> Result<RelayRecord> {
        let record = self.run_experiment(relay)?;
        let ended = match record.done.outcome {
            ExperimentOutcome::Ran => Ok(()),
            ExperimentOutcome::Aborted(code) => Err(Abort::from_code(code).ok_or_else(|| {
                Error::invalid(format!("the device answered an unknown abort code {code}"))
            })?),
        };
        Ok(RelayRecord {
            ended,
            ran: record.done.ran,
            y: record.y,
            u: record.u,
        })
    }
}

/// The loop's model as a device: each run from rest (state 0), the
/// measurement with Gaussian noise from one seeded stream.
struct OnModel<'a> {
    definition: &'a LoopDefinition,
    normal: Normal<f32>,
    rng: Pcg64Mcg,
}

impl RunsRelay for OnModel<'_> {
    fn capacity(&self) -> u32 {
        RECORD as u32
    }

    fn run(&mut self, relay: RelayConfig) -> Result<RelayRecord> {
        let setup = &self.definition.setup;
        let mut plant = setup
            .model
            .discretize(setup.sample_time)?
            .dynamic_plant()
            .map_err(|e| Error::invalid(format!("plant: {e}")))?;
        let (mut ys, mut us) = (vec![0.0; RECORD], vec![0.0; RECORD]);
        let mut experiment = Relay::new(&relay, setup.limits, &mut ys, &mut us)
            .map_err(|e| Error::invalid(format!("relay: {e}")))?;
        let ended = loop {
            let y = plant.output() + self.normal.sample(&mut self.rng);
            let sample = experiment.update(y);
            plant.step(sample.output);
            match sample.progress {
                Progress::Running => {}
                Progress::Done(_) => break Ok(()),
                Progress::Aborted(why) => break Err(why),
            }
        };
        let (ran, n) = (experiment.ran(), experiment.recorded());
        ys.truncate(n);
        us.truncate(n);
        Ok(RelayRecord {
            ended,
            ran,
            y: ys,
            u: us,
        })
    }
}

/// The relay a host asks for: around `bias ± amplitude`, after holding the
/// bias `settle` samples and listening to the last `listen` of them (the
/// operating point and, without `hysteresis`, the noise band), each run
/// from rest within `budget` samples, the output at `rest` after each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelayPlan {
    /// The output switched around.
    pub bias: f32,
    /// How far.
    pub amplitude: f32,
    /// A fixed hysteresis; `None`: three noise deviations, listened to.
    pub hysteresis: Option<f32>,
    /// Samples of the hold at the bias, from rest.
    pub settle: u32,
    /// Its last samples listened to.
    pub listen: u32,
    /// The most samples of a relay run.
    pub budget: u32,
    /// The measurement must stay within it.
    pub band: [f32; 2],
    /// The output after each run and on an abort.
    pub rest: f32,
    /// The runs switch between `bias + (asymmetry ± 1)·amplitude`: an
    /// asymmetric relay (the hold stays at `bias`).
    pub asymmetry: f32,
    /// A reverse-acting process; `None`: judged from the hold, by whether
    /// `y` moved against the output's step from rest to the bias.
    pub reverse: Option<bool>,
}

impl RelayPlan {
    /// The hold at the bias: its last samples recorded, as many as `capacity`.
    pub fn hold(&self, capacity: u32) -> RelayConfig {
        let total = self.settle.saturating_add(self.listen);
        RelayConfig::new(self.bias, 0.0, total)
            .recording_from(total.saturating_sub(capacity))
            .with_safety_band(self.band[0], self.band[1])
            .with_rest_output(self.rest)
    }

    /// A relay run of the budget with `lead` around `centre ± hysteresis`
    /// (`around`): its last samples recorded, as many as `capacity`.
    pub fn run(&self, around: [f32; 2], lead: f32, reverse: bool, capacity: u32) -> RelayConfig {
        self.run_for(self.budget, around, lead, reverse, capacity)
    }

    /// [`run`](Self::run) of `samples` samples rather than the budget.
    pub fn run_for(
        &self,
        samples: u32,
        [centre, hysteresis]: [f32; 2],
        lead: f32,
        reverse: bool,
        capacity: u32,
    ) -> RelayConfig {
        let bias = self.bias + self.asymmetry * self.amplitude;
        let relay = RelayConfig::new(bias, self.amplitude, samples)
            .around(centre, hysteresis)
            .with_lead(lead)
            .recording_from(samples.saturating_sub(capacity))
            .with_safety_band(self.band[0], self.band[1])
            .with_rest_output(self.rest);
        if reverse {
            relay.reverse_acting()
        } else {
            relay
        }
    }

    /// Whether a device with output `limits` runs both, checked before
    /// anything runs.
    ///
    /// # Errors
    /// What [`RelayConfig::check`] refuses, in words.
    pub fn check(&self, limits: pid_core::OutputLimits) -> Result<()> {
        if self.asymmetry.is_nan() || self.asymmetry.abs() >= 1.0 {
            return Err(Error::invalid(format!(
                "the relay's asymmetry {} must lie within (-1, 1): its two outputs either side of the bias",
                self.asymmetry
            )));
        }
        let run = self.run([0.0, self.hysteresis.unwrap_or(0.0)], 0.0, false, 1);
        self.hold(1)
            .check(limits)
            .and_then(|()| run.check(limits))
            .map_err(|e| {
                Error::invalid(format!(
                    "the relay around {} ± {} within the outputs [{}, {}]: {e}",
                    self.bias,
                    self.amplitude,
                    limits.min(),
                    limits.max()
                ))
            })
    }
}

/// What a relay found: the ultimate point or why not, with its records.
#[derive(Clone, Debug, PartialEq)]
pub struct Locked {
    /// The ultimate point, or why the relay stopped.
    pub outcome: std::result::Result<RelayResult, Abort>,
    /// Samples run in all (the hold and every relay run).
    pub samples: u32,
    /// The hold's record (from rest when it fits: a bump to the bias).
    pub hold: RelayRecord,
    /// The last relay run's record.
    pub last: Option<RelayRecord>,
}

/// The host's relay on `device`: the hold at the bias (the operating point
/// and noise band from its last `listen` samples), then relay runs from
/// rest, each with the lead [`PhaseLock`] chooses, until the oscillation's
/// phase is locked to −180°. The first run lasts twice the hold, the
/// next ones as long as the last took to settle and [`RUN_MARGIN_PERIODS`]
/// periods more; one that does not settle so runs again for the plan's
/// budget.
///
/// # Errors
/// The device's (the link, a refused configuration).
pub fn lock_ultimate(device: &mut dyn RunsRelay, plan: &RelayPlan) -> Result<Locked> {
    let capacity = device.capacity();
    let hold = device.run(plan.hold(capacity))?;
    let mut samples = hold.ran;
    let stopped = |why, samples, hold, last| Locked {
        outcome: Err(why),
        samples,
        hold,
        last,
    };
    if let Err(why) = hold.ended {
        return Ok(stopped(why, samples, hold, None));
    }
    let heard = &hold.y[hold.y.len().saturating_sub(plan.listen as usize)..];
    let Some(listened) = Listened::of(heard) else {
        return Ok(stopped(Abort::NonFinite, samples, hold, None));
    };
    let hysteresis = plan.hysteresis.unwrap_or(listened.hysteresis());
    let reverse = plan
        .reverse
        .unwrap_or_else(|| moved_against(&hold.y, plan.bias - plan.rest));
    let mut lock = PhaseLock::new(listened.centre, hysteresis);
    let around = [listened.centre, hysteresis];
    // A real process runs in real time: the first run lasts twice the
    // hold (which settled the process at the bias), the next ones as long
    // as the last took to settle and RUN_MARGIN_PERIODS periods more, and
    // a run that did not settle so is run again for the whole budget.
    let mut length = plan
        .settle
        .saturating_add(plan.listen)
        .saturating_mul(2)
        .min(plan.budget);
    // A run of `length` samples with `lead`: its record, and its
    // oscillation or why there is none.
    let mut measured = |length: u32, lead: f32, samples: &mut u32| -> Result<_> {
        let run = device.run(plan.run_for(length, around, lead, reverse, capacity))?;
        *samples = samples.saturating_add(run.ran);
        let seen = run
            .ended
            .and_then(|()| Oscillation::measure(&run.y, &run.u, lead, reverse));
        Ok((run, seen))
    };
    loop {
        let lead = lock.lead();
        let (mut run, mut seen) = measured(length, lead, &mut samples)?;
        if seen == Err(Abort::NotSettled) && length < plan.budget {
            (run, seen) = measured(plan.budget, lead, &mut samples)?;
        }
        match seen {
            Err(why) => return Ok(stopped(why, samples, hold, Some(run))),
            Ok(seen) => {
                if let Some(result) = lock.add(seen) {
                    return Ok(Locked {
                        outcome: Ok(result),
                        samples,
                        hold,
                        last: Some(run),
                    });
                }
                let recorded_from = run.ran.saturating_sub(run.y.len() as u32);
                let margin = RUN_MARGIN_PERIODS * (seen.window_len / 2);
                length = recorded_from
                    .saturating_add(seen.settled_by)
                    .saturating_add(margin)
                    .min(plan.budget);
            }
        }
    }
}

/// Periods a relay run lasts after the first run's settling time.
pub const RUN_MARGIN_PERIODS: u32 = 4;

/// Whether `y`, a record from rest of a step of `step`, moved against it:
/// the mean of its last tenth less its first sample, of the other sign.
pub fn moved_against(y: &[f32], step: f32) -> bool {
    let tail = &y[y.len() - y.len() / 10..];
    let end = tail.iter().map(|&v| f64::from(v)).sum::<f64>() / tail.len().max(1) as f64;
    let moved = end - y.first().map_or(0.0, |&v| f64::from(v));
    moved * f64::from(step) < 0.0
}

/// The relay plan for `definition`: the same on the model and on a device.
fn plan(definition: &LoopDefinition, settings: &RelaySettings) -> Result<(RelayPlan, String)> {
    let setup = &definition.setup;
    let (bias, amplitude, chosen) = bias_and_amplitude(definition, settings.amplitude)?;
    let samples = setup.test.samples;
    let plan = RelayPlan {
        bias,
        amplitude,
        hysteresis: settings.hysteresis,
        asymmetry: settings.asymmetry,
        // Settle at the bias first for one episode's length, several
        // residence times, as an engineer waits for the process to come to
        // rest; each run from rest then takes ten episodes' worth.
        settle: samples,
        listen: DEFAULT_LISTEN,
        budget: samples.saturating_mul(10).max(4096),
        band: [f32::NEG_INFINITY, f32::INFINITY],
        rest: bias,
        reverse: Some(setup.direction == Direction::Reverse),
    };
    // Checked here, before anything runs, as the device checks it.
    plan.check(setup.limits)?;
    let chosen = if plan.asymmetry == 0.0 {
        chosen
    } else {
        let centre = bias + plan.asymmetry * amplitude;
        format!(
            "{chosen}; asymmetric ({}): its runs switch between {} and {}",
            plan.asymmetry,
            centre - amplitude,
            centre + amplitude
        )
    };
    Ok((plan, chosen))
}

/// Runs the relay on `definition`'s model (with `settings`' noise) or on a
/// device, and sets its estimate beside the sampled loop's exact point; the
/// last run's record.
///
/// # Errors
/// Bad settings, a plant that cannot be stepped, the device link.
pub fn relay(
    definition: &LoopDefinition,
    settings: &RelaySettings,
    on: &RelayOn,
) -> Result<(RelayReport, Vec<f32>, Vec<f32>)> {
    if !(settings.noise_std.is_finite() && settings.noise_std >= 0.0) {
        return Err(Error::invalid("--noise-std must be finite and ≥ 0"));
    }
    let (plan, chosen) = plan(definition, settings)?;
    let locked = match on {
        RelayOn::Model => {
            let normal = Normal::new(0.0, settings.noise_std)
                .map_err(|_| Error::invalid("--noise-std must be finite and ≥ 0"))?;
            let mut model = OnModel {
                definition,
                normal,
                rng: Pcg64Mcg::seed_from_u64(settings.seed),
            };
            lock_ultimate(&mut model, &plan)?
        }
        RelayOn::Device(spec, timing) => {
            let reopen = spec.clone();
            let mut device = DeviceRunner::connect(spec.open()?, definition, 0, *timing)?
                .reconnecting(Box::new(move || reopen.open()));
            lock_ultimate(&mut device, &plan)?
        }
    };
    let setup = &definition.setup;
    let exact = exact_ultimate_point(definition)?;
    let dt = setup.sample_time;
    let measured = locked.outcome.ok().map(|r| Measured {
        ku: f64::from(r.ultimate_gain),
        pu: f64::from(r.period_samples) * dt,
        phase_deg: f64::from(r.phase_deg),
        centre: r.centre,
        hysteresis: r.hysteresis,
        amplitude: r.amplitude,
        lead: r.lead,
        trials: r.trials,
        dead_time: f64::from(r.dead_time_samples) * dt,
    });
    let error = |m: f64, e: f64| 100.0 * (m / e - 1.0);
    let (ku_error_pct, pu_error_pct) = match (measured, exact) {
        (Some(m), Some(e)) => (Some(error(m.ku, e.ku)), Some(error(m.pu, e.pu))),
        _ => (None, None),
    };
    let report = RelayReport {
        plant: match on {
            RelayOn::Model => "the loop's model (simulated)".into(),
            RelayOn::Device(spec, _) => format!("the device at {spec}"),
        },
        bias: plan.bias,
        amplitude: plan.amplitude,
        chosen,
        noise_std: match on {
            RelayOn::Model => settings.noise_std,
            RelayOn::Device(..) => 0.0,
        },
        seed: settings.seed,
        samples: locked.samples,
        aborted: locked.outcome.err().map(describe),
        measured,
        exact,
        model_dead_time: setup.model.dead_time(),
        ku_error_pct,
        pu_error_pct,
    };
    let last = locked.last.unwrap_or(locked.hold);
    Ok((report, last.y, last.u))
}

/// An abort as the report says it.
pub fn describe(abort: Abort) -> &'static str {
    match abort {
        Abort::NonFinite => "a measurement was not finite",
        Abort::OutOfBand => "the measurement left the safety band",
        Abort::NotSettled => {
            "the oscillation did not settle within the sample budget (its last periods differ)"
        }
        Abort::RecordTooShort => "four periods of the oscillation do not fit the record",
    }
}
