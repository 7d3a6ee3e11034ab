//! `pidtune relay`: the device's relay experiment (`commission-core`) run on
//! the loop's simulated plant, with measurement noise, and its `Ku`, `Pu`
//! set beside the exact values of the sampled loop.

use crate::error::{Error, Result};
use commission_core::{Abort, Progress, Relay, RelayConfig, RelayResult};
use loop_file::LoopDefinition;
use pid_core::Gains;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;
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
    /// The output the relay switched around: the input that holds the
    /// step test's setpoint, kept at least the amplitude inside the limits.
    pub bias: f32,
    /// The relay's amplitude.
    pub amplitude: f32,
    /// Why these two.
    pub chosen: String,
    /// The measurement noise's standard deviation.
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

/// An ultimate point: the proportional gain at the stability limit and the
/// period of the oscillation there.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct UltimatePoint {
    /// `Ku`.
    pub ku: f64,
    /// `Pu` (s).
    pub pu: f64,
}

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

/// Runs the relay on `definition`'s plant, settled at the bias first, with
/// `settings`' noise.
///
/// # Errors
/// Bad settings, a plant that cannot be stepped.
pub fn relay(definition: &LoopDefinition, settings: &RelaySettings) -> Result<RelayReport> {
    if !(settings.noise_std.is_finite() && settings.noise_std >= 0.0) {
        return Err(Error::invalid("--noise-std must be finite and ≥ 0"));
    }
    let setup = &definition.setup;
    let (bias, amplitude, chosen) = bias_and_amplitude(definition, settings.amplitude)?;
    let samples = setup.test.samples;
    let invalid = |e: commission_core::ExperimentError| Error::invalid(format!("relay: {e}"));
    let mut config = RelayConfig::new(setup.limits, bias, amplitude)
        .map_err(invalid)?
        // Ten episodes of the loop: each several residence times long.
        .with_budget(samples.saturating_mul(10).max(4096))
        .map_err(invalid)?;
    if let Some(h) = settings.hysteresis {
        config = config.with_hysteresis(h).map_err(invalid)?;
    }
    if setup.direction == Direction::Reverse {
        config = config.reverse_acting();
    }
    let mut plant = setup
        .model
        .discretize(setup.sample_time)?
        .dynamic_plant()
        .map_err(|e| Error::invalid(format!("plant: {e}")))?;
    // Settle at the bias first: one episode's length, several residence
    // times, as an engineer waits for the process to come to rest.
    for _ in 0..samples {
        plant.step(bias);
    }
    let normal = Normal::new(0.0, settings.noise_std)
        .map_err(|_| Error::invalid("--noise-std must be finite and ≥ 0"))?;
    let mut rng = Pcg64Mcg::seed_from_u64(settings.seed);
    let mut experiment = Relay::<RECORD>::new(&config);
    let mut ran = 0u32;
    let outcome: std::result::Result<RelayResult, Abort> = loop {
        let y = plant.output() + normal.sample(&mut rng);
        let sample = experiment.update(y);
        ran += 1;
        match sample.progress {
            Progress::Running => plant.step(sample.output),
            Progress::Done(result) => break Ok(result),
            Progress::Aborted(why) => break Err(why),
        }
    };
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
    Ok(RelayReport {
        bias,
        amplitude,
        chosen,
        noise_std: settings.noise_std,
        seed: settings.seed,
        samples: ran,
        aborted: outcome.err().map(describe),
        measured,
        exact,
        ku_error_pct,
        pu_error_pct,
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
