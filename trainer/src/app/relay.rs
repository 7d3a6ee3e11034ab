//! `pidtune relay`: the device's relay experiment (`commission-core`) run on
//! the loop's simulated plant, with measurement noise, and its `Ku`, `Pu`
//! set beside the exact values of the sampled loop.

use crate::error::{Error, Result};
use commission_core::{Abort, Progress, Relay};
use link_core::{ExperimentOutcome, RelayEstimate, RunRelay};
use loop_file::LoopDefinition;
use pid_core::Gains;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;
use runners::link::RunnerSpec;
use runners::{DeviceRunner, Experiment, LinkTiming};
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
    /// Samples the experiment ran (listening included).
    pub samples: u32,
    /// Why it stopped early, if it did.
    pub aborted: Option<&'static str>,
    /// The relay's result, if the oscillation settled.
    pub measured: Option<Measured>,
    /// The sampled loop's ultimate point under proportional control, from
    /// its exact frequency response (SEMANTICS §7); `None` without a phase
    /// crossover.
    pub exact: Option<UltimatePoint>,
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
    /// Settled oscillations measured.
    pub trials: u8,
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
    /// On a device over a link (docs/WIRE.md, protocol 2).
    Device(RunnerSpec, LinkTiming),
}

/// What the relay ran and saw.
struct Ran {
    outcome: std::result::Result<RelayEstimate, Abort>,
    samples: u32,
    y: Vec<f32>,
    u: Vec<f32>,
}

/// The relay request for `definition`: the same on the model and on a
/// device.
fn request(definition: &LoopDefinition, settings: &RelaySettings) -> Result<(RunRelay, String)> {
    let setup = &definition.setup;
    let (bias, amplitude, chosen) = bias_and_amplitude(definition, settings.amplitude)?;
    let samples = setup.test.samples;
    let request = RunRelay {
        id: 0,
        bias,
        amplitude,
        hysteresis: settings.hysteresis,
        // Settle at the bias first for one episode's length, several
        // residence times, as an engineer waits for the process to come to
        // rest; then ten episodes' worth for the relay.
        settle: samples,
        listen: commission_core::DEFAULT_LISTEN,
        budget: samples.saturating_mul(11).max(4096),
        band: [f32::NEG_INFINITY, f32::INFINITY],
        rest: bias,
        reverse: setup.direction == Direction::Reverse,
    };
    // Checked here, before anything runs, as the device checks it.
    request
        .config(setup.limits)
        .map_err(|e| Error::invalid(format!("relay: {e}")))?;
    Ok((request, chosen))
}

/// Runs the relay on `definition`'s model (with `settings`' noise) or on a
/// device, and sets its estimate beside the sampled loop's exact point.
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
    let (asked, chosen) = request(definition, settings)?;
    let ran = match on {
        RelayOn::Model => on_model(definition, settings, &asked)?,
        RelayOn::Device(spec, timing) => on_device(definition, spec, *timing, asked)?,
    };
    let setup = &definition.setup;
    let (bias, amplitude) = (asked.bias, asked.amplitude);
    let outcome = ran.outcome;
    let exact = exact_ultimate_point(definition)?;
    let dt = setup.sample_time;
    let measured = outcome.ok().map(|r| Measured {
        ku: f64::from(r.ultimate_gain),
        pu: f64::from(r.period_samples) * dt,
        phase_deg: f64::from(r.phase_deg),
        centre: r.centre,
        hysteresis: r.hysteresis,
        amplitude: r.amplitude,
        lead: r.lead,
        trials: r.trials,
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
        bias,
        amplitude,
        chosen,
        noise_std: match on {
            RelayOn::Model => settings.noise_std,
            RelayOn::Device(..) => 0.0,
        },
        seed: settings.seed,
        samples: ran.samples,
        aborted: outcome.err().map(describe),
        measured,
        exact,
        ku_error_pct,
        pu_error_pct,
    };
    Ok((report, ran.y, ran.u))
}

fn on_model(
    definition: &LoopDefinition,
    settings: &RelaySettings,
    asked: &RunRelay,
) -> Result<Ran> {
    let setup = &definition.setup;
    let config = asked
        .config(setup.limits)
        .map_err(|e| Error::invalid(format!("relay: {e}")))?;
    let mut plant = setup
        .model
        .discretize(setup.sample_time)?
        .dynamic_plant()
        .map_err(|e| Error::invalid(format!("plant: {e}")))?;
    let normal = Normal::new(0.0, settings.noise_std)
        .map_err(|_| Error::invalid("--noise-std must be finite and ≥ 0"))?;
    let mut rng = Pcg64Mcg::seed_from_u64(settings.seed);
    let (mut ys, mut us) = (vec![0.0; RECORD], vec![0.0; RECORD]);
    let mut experiment = Relay::new(&config, &mut ys, &mut us);
    let mut samples = 0u32;
    let outcome = loop {
        let y = plant.output() + normal.sample(&mut rng);
        let sample = experiment.update(y);
        samples += 1;
        plant.step(sample.output);
        match sample.progress {
            Progress::Running => {}
            Progress::Done(result) => break Ok(RelayEstimate::from(result)),
            Progress::Aborted(why) => break Err(why),
        }
    };
    let (y, u) = experiment.record().iter().unzip();
    Ok(Ran {
        outcome,
        samples,
        y,
        u,
    })
}

fn on_device(
    definition: &LoopDefinition,
    spec: &RunnerSpec,
    timing: LinkTiming,
    asked: RunRelay,
) -> Result<Ran> {
    let reopen = spec.clone();
    let mut device = DeviceRunner::connect(spec.open()?, definition, 0, timing)?
        .reconnecting(Box::new(move || reopen.open()));
    let record = device.run_experiment(Experiment::Relay(asked))?;
    let outcome = match record.done.outcome {
        ExperimentOutcome::Relay(estimate) => Ok(estimate),
        ExperimentOutcome::Aborted(code) => Err(Abort::from_code(code).ok_or_else(|| {
            Error::invalid(format!("the device answered an unknown abort code {code}"))
        })?),
        ExperimentOutcome::Bump => {
            return Err(Error::invalid(
                "the device answered the relay with a bump test",
            ));
        }
    };
    Ok(Ran {
        outcome,
        samples: record.done.ran,
        y: record.y,
        u: record.u,
    })
}

/// An abort as the report says it.
pub fn describe(abort: Abort) -> &'static str {
    match abort {
        Abort::NonFinite => "a measurement was not finite",
        Abort::OutOfBand => "the measurement left the safety band",
        Abort::NotSettled => "the oscillation did not settle within the sample budget",
        Abort::RecordTooShort => "two periods of the oscillation do not fit the record",
    }
}
