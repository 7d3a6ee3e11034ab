//! `pidtune commission`: a loop file from nothing but a device. A bump test
//! or a relay on the device's own loop (the relay's hold at its bias is a
//! bump too), the model set identified from the bump's record (held to the
//! relay's ultimate point), the derived baseline certified on the set (all
//! as `identify` does), then one supervised episode of that baseline on
//! the device, against the model's prediction, before the loop file is
//! written.

use super::identify::{IdentifyReport, IdentifyRequest, identify_checked};
use super::relay::{RelayPlan, RunsRelay, lock_ultimate};
use super::simulate::write_trajectory;
use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::fs::check_outputs;
use commission_core::{DEFAULT_LISTEN, RelayConfig};
use loop_file::LoopDefinition;
use runners::link::RunnerSpec;
use runners::{DeviceRunner, EpisodeRunner, LinkTiming, SimulatedRunner};
use serde::Serialize;
use std::path::Path;

/// What `commission` is asked for.
#[derive(Clone, Debug, PartialEq)]
pub struct CommissionRequest {
    /// The bump's size, in output units (from `rest`); `None`: no bump
    /// but the relay's hold at its bias.
    pub size: Option<f32>,
    /// The output before the bump, held by the device at rest.
    pub rest: f32,
    /// Samples of the bump; `None`: as many as the device holds.
    pub samples: Option<u32>,
    /// `y` must stay within this band during the bump (the device aborts,
    /// its output back to `rest`, when it leaves); `None`: no band.
    pub band: Option<[f32; 2]>,
    /// `[loop] setpoint` of the loop written; `None`: `identify`'s.
    pub setpoint: Option<f64>,
    /// Run a relay (after the bump), whose ultimate point the fits must
    /// predict: around the middle of the bump's range with half its size
    /// as amplitude, or `Some(a)` as amplitude; without a bump, around
    /// `rest + a`, its amplitude `a` (by default [`RELAY_FRACTION`] of the
    /// output range), so that its hold at the bias is a bump of `a` from
    /// rest.
    pub relay: Option<Option<f32>>,
}

/// The relay `commission` ran, and what it measured.
#[derive(Serialize, Clone, Debug)]
pub struct RelayRun {
    /// The output it switched around.
    pub bias: f32,
    /// Its amplitude.
    pub amplitude: f32,
    /// Samples it ran in all: its hold at the bias and every run.
    pub samples: u32,
    /// Its runs (each with its own lead).
    pub runs: u8,
    /// The apparent dead time of its last oscillation (s): from each
    /// switch to the measurement's turn (`commission_core::Oscillation`).
    pub dead_time: f64,
    /// The ultimate point it measured.
    pub measured: super::identify::UltimatePoint,
}

/// How the device's own episode of the certified baseline compares with
/// the model's.
#[derive(Serialize, Clone, Debug)]
pub struct Verification {
    /// The episode's MSE on the device: its cost, or in a load-weighted
    /// episode (`[objective] load`) the plain mean of the squared errors,
    /// whose noise the load part's weight would count `β` times.
    pub mse_device: f64,
    /// The same episode on the identified model.
    pub mse_model: f64,
    /// `y` at the episode's first sample on the device, as a deviation
    /// from the loop's rest (the device converts at `[loop] rest`): near 0
    /// for a device at the rest its bump started from.
    pub y0_device: f64,
    /// Whether the device switched to the baseline (it runs the baseline).
    pub switched: bool,
    /// The RMS of the device's `y` less the model's over the episode, as a
    /// fraction of the setpoint: how far the response's shape departs
    /// from the prediction.
    pub y_departure: f64,
}

/// What `commission` reports.
#[derive(Serialize, Clone, Debug)]
pub struct CommissionReport {
    /// `--loop`.
    pub link: String,
    /// The device's sample time and output limits, from its hello.
    pub sample_time: f64,
    /// Its output limits.
    pub u_limits: [f64; 2],
    /// Samples the bump ran, and recorded (the relay's hold without a
    /// bump).
    pub bump_samples: u32,
    /// The record identified: the bump's, or the relay's hold.
    pub identified_from: &'static str,
    /// The relay, when `--relay` ran one.
    pub relay: Option<RelayRun>,
    /// The identification of the bump's record.
    pub identify: IdentifyReport,
    /// The baseline's episode on the device against the model.
    pub verification: Verification,
}

/// The largest ratio between the device's and the model's episode cost
/// that `commission` accepts, either way: the fit's error and the noise
/// move it by tens of per cent on a plant the model does not match
/// exactly. (A scale factor in `y` is absorbed by the bump's fit; what
/// this catches is a device that behaves otherwise in closed loop than in
/// its bump.)
pub const MAX_COST_RATIO: f64 = 2.0;

/// The largest RMS of the device's `y` less the model's over the baseline's
/// episode, as a fraction of the setpoint. A fitted model follows its
/// device within about 1 % (the example heater: 0.35–0.8 %); a heater
/// reporting tenths of a degree to a loop in degrees departs by 29 %, at a
/// cost only 1.3× the model's (its loop gain is ten times the model's, so
/// it rises faster, not more dearly).
pub const MAX_DEPARTURE: f64 = 0.1;

/// The largest `|y|` at the episode's first sample, as a fraction of the
/// setpoint: a device at the rest its bump started from (in deviations,
/// converted at `[loop] rest`).
pub const MAX_REST_FRACTION: f64 = 0.1;

/// Runs the bump on the device at `link` (and the relay, with
/// `request.relay`: its record to `relay_record`), identifies the record
/// (written to `record`, as `t,u,y`; the fits held to the relay's
/// ultimate point), verifies the baseline with one episode on the device,
/// and writes the loop file to `out`.
///
/// # Errors
/// A refused or lost link, an aborted bump, a record identify refuses, a
/// device whose episode disagrees with the model (nothing is written
/// then but the record).
pub fn commission(
    link: &RunnerSpec,
    timing: LinkTiming,
    request: &CommissionRequest,
    out: &Path,
    record: &Path,
    relay_record: &Path,
    plot: Option<&Path>,
) -> Result<CommissionReport> {
    let mut outputs = vec![("--out", out), ("--record", record)];
    if request.relay.is_some() {
        outputs.push(("the relay's record", relay_record));
    }
    outputs.extend(plot.map(|p| ("--plot", p)));
    check_outputs(&outputs, &[])?;
    let step = match (request.size, request.relay) {
        (Some(size), _) if size.is_finite() && size != 0.0 => Some(size),
        (Some(_), _) => return Err(Error::invalid("--step must be a finite non-zero size")),
        (None, Some(_)) => None,
        (None, None) => {
            return Err(Error::invalid(
                "commission needs --step SIZE, --relay, or both",
            ));
        }
    };
    if !request.rest.is_finite() {
        return Err(Error::invalid("--rest must be a finite output"));
    }
    let reopen = link.clone();
    let mut device = DeviceRunner::commissioning(link.open()?, timing)?
        .reconnecting(Box::new(move || reopen.open()));
    let hello = *device.hello();
    let own = hello.settings;
    let dt = f64::from(own.sample_time);
    let [lo, hi] = own.limits;
    let limits = pid_core::OutputLimits::new(lo, hi)?;
    if let Some(size) = step {
        let bumped = request.rest + size;
        if !(lo..=hi).contains(&request.rest) || !(lo..=hi).contains(&bumped) {
            return Err(Error::invalid(format!(
                "--rest {} and --rest + --step {bumped} must lie within the device's output limits [{lo}, {hi}]",
                request.rest
            )));
        }
    }
    let samples = request.samples.unwrap_or(hello.max_samples);
    if samples < 2 * DEFAULT_LISTEN || samples > hello.max_samples {
        return Err(Error::invalid(format!(
            "--samples {samples}: the device holds {} to {} samples of a bump",
            2 * DEFAULT_LISTEN,
            hello.max_samples
        )));
    }
    let band = request.band.unwrap_or([f32::NEG_INFINITY, f32::INFINITY]);
    // The relay is checked before anything runs on the device.
    let relay = request
        .relay
        .map(|amplitude| relay_plan(request, step, amplitude, limits, samples))
        .transpose()?;
    let bump = match step {
        Some(size) => {
            let ran = device.run(
                RelayConfig::bump(request.rest, size, samples).with_safety_band(band[0], band[1]),
            )?;
            if let Err(why) = ran.ended {
                return Err(Error::invalid(format!(
                    "the bump test stopped after {} samples: {}; its output is back at --rest {}",
                    ran.ran,
                    super::relay::describe(why),
                    request.rest
                )));
            }
            write_trajectory(record, &ran.y, &ran.u, dt)?;
            Some(ran)
        }
        None => None,
    };
    // Without a bump, the relay's hold is the record identified: written
    // as soon as it has run, whatever the relay does next.
    let hold_record = bump.is_none().then_some(record);
    let relay = match relay {
        Some(plan) => Some(run_relay(
            &mut device,
            request,
            &plan,
            relay_record,
            hold_record,
        )?),
        None => None,
    };
    let (bump_samples, identified_from) = match (&bump, &relay) {
        (Some(b), _) => (b.ran, "the bump test"),
        (None, Some((_, hold))) => (hold.ran, "the relay's hold at its bias (a bump from rest)"),
        (None, None) => {
            return Err(Error::invalid(
                "commission needs --step SIZE, --relay, or both",
            ));
        }
    };
    let relay = relay.map(|(run, _)| run);
    drop(device);

    let identify_request = IdentifyRequest {
        u_rest: Some(f64::from(request.rest)),
        setpoint: request.setpoint,
        u_limits: Some([
            f64::from(lo) - f64::from(request.rest),
            f64::from(hi) - f64::from(request.rest),
        ]),
        max_samples: Some(hello.max_samples),
        ultimate: relay.as_ref().map(|r| r.measured),
        ..IdentifyRequest::default()
    };
    let mut verification = None;
    let identified = identify_checked(record, &identify_request, out, plot, |text| {
        let (checked, lines) = verify(link, timing, text, out)?;
        verification = Some(checked);
        Ok(lines)
    })?;
    let verification = verification
        .ok_or_else(|| Error::invalid("the loop was written without its verification"))?;
    Ok(CommissionReport {
        link: link.to_string(),
        sample_time: dt,
        u_limits: [f64::from(lo), f64::from(hi)],
        bump_samples,
        identified_from,
        relay,
        identify: identified,
        verification,
    })
}

/// The fewest steps of a quantised `y` a relay's oscillation must span
/// peak to peak to be measured: the example heater's 0.32 °C sensor at
/// ±20 % of power spans one, and its "Pu" of 16 s is the quantiser's, not
/// the plant's (whose models put it at 22–29 s).
pub const MIN_RELAY_STEPS: f32 = 4.0;

/// A relay's amplitude without a bump, as a fraction of the device's
/// output range, by default.
pub const RELAY_FRACTION: f32 = 0.1;

/// The relay of `request`: after a bump of `step`, around the middle of
/// the bump's range, `amplitude` (default half the bump's size) either
/// way, so that it drives the actuator only where the bump already did;
/// without one, around `rest + amplitude` (default [`RELAY_FRACTION`] of
/// the range), so that it switches between the rest output and twice the
/// amplitude above it. It holds the bias for `samples` (from rest: the
/// device's whole record), the last [`DEFAULT_LISTEN`] listened to; its
/// runs from rest last as [`lock_ultimate`] sizes them, within a budget of
/// ten holds (4096 samples at least). Checked against the device's output
/// `limits`.
///
/// # Errors
/// A relay the device would refuse, named before anything runs.
fn relay_plan(
    request: &CommissionRequest,
    step: Option<f32>,
    amplitude: Option<f32>,
    limits: pid_core::OutputLimits,
    samples: u32,
) -> Result<RelayPlan> {
    let (bias, amplitude) = match step {
        Some(size) => (
            request.rest + 0.5 * size,
            amplitude.unwrap_or(0.5 * size.abs()),
        ),
        None => {
            let a = amplitude.unwrap_or(RELAY_FRACTION * (limits.max() - limits.min()));
            (request.rest + a, a)
        }
    };
    if !(amplitude.is_finite() && amplitude > 0.0) {
        return Err(Error::invalid("--relay-amplitude must be > 0"));
    }
    let plan = RelayPlan {
        bias,
        amplitude,
        hysteresis: None,
        asymmetry: 0.0,
        settle: samples - DEFAULT_LISTEN,
        listen: DEFAULT_LISTEN,
        budget: samples.saturating_mul(10).max(4096),
        band: request.band.unwrap_or([f32::NEG_INFINITY, f32::INFINITY]),
        rest: request.rest,
        reverse: None,
    };
    plan.check(limits)
        .map_err(|e| Error::invalid(format!("--relay: {e}")))?;
    Ok(plan)
}

/// Runs the relay `plan` on the device and writes its last run's record to
/// `path` (and its hold's to `hold_path`); what it measured, and its
/// hold's record.
fn run_relay(
    device: &mut DeviceRunner,
    request: &CommissionRequest,
    plan: &RelayPlan,
    path: &Path,
    hold_path: Option<&Path>,
) -> Result<(RelayRun, super::relay::RelayRecord)> {
    let dt = f64::from(device.hello().settings.sample_time);
    let locked = lock_ultimate(device, plan)?;
    if let Some(hold_path) = hold_path {
        write_trajectory(hold_path, &locked.hold.y, &locked.hold.u, dt)?;
    }
    let last = locked.last.as_ref().unwrap_or(&locked.hold);
    write_trajectory(path, &last.y, &last.u, dt)?;
    let estimate = match locked.outcome {
        Ok(estimate) => estimate,
        Err(why) => {
            return Err(Error::invalid(format!(
                "the relay stopped after {} samples: {}; its output is back at --rest {}; \
                 nothing written but the records",
                locked.samples,
                super::relay::describe(why),
                request.rest
            )));
        }
    };
    // The smallest step y takes in the record: a quantised sensor's
    // resolution (0 for a clean one).
    let resolution = last
        .y
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|&d| d > 0.0)
        .fold(f32::INFINITY, f32::min);
    let span = 2.0 * estimate.amplitude;
    let lost = if span < MIN_RELAY_STEPS * resolution {
        Some(format!(
            "its peak-to-peak {span:.4} spans under {MIN_RELAY_STEPS} of y's steps of \
             {resolution:.4}"
        ))
    } else if estimate.amplitude < 2.0 * estimate.hysteresis {
        Some(format!(
            "its amplitude is under twice the noise band's hysteresis {:.4}",
            estimate.hysteresis
        ))
    } else {
        None
    };
    if let Some(why) = lost {
        return Err(Error::invalid(format!(
            "the relay's oscillation, y ±{:.4}, is lost in the measurement ({why}), so its Ku \
             and Pu are not measured: a larger --relay-amplitude, or commission with --step \
             and without --relay; nothing written but the records",
            estimate.amplitude
        )));
    }
    let run = RelayRun {
        bias: plan.bias,
        amplitude: plan.amplitude,
        samples: locked.samples,
        runs: estimate.trials,
        dead_time: f64::from(estimate.dead_time_samples) * dt,
        measured: super::identify::UltimatePoint {
            ku: f64::from(estimate.ultimate_gain),
            pu: f64::from(estimate.period_samples) * dt,
        },
    };
    Ok((run, locked.hold))
}

/// The certified baseline of the loop file `text` for one supervised
/// episode on the device (which adopts the loop) and on the model; an
/// error when they disagree beyond what the fit and the noise explain.
fn verify(
    link: &RunnerSpec,
    timing: LinkTiming,
    text: &str,
    out: &Path,
) -> Result<(Verification, Vec<String>)> {
    let (_, definition) = TrainConfig::resolved_from_text(text, out, "default", sim::Case::Two)?;
    let mut device = DeviceRunner::connect(link.open()?, &definition, 0, timing)?;
    let on_device = device.run_episode(definition.setup.baseline)?;
    let checked = agreement(&definition, &on_device).map_err(|disagreement| {
        Error::invalid(match disagreement {
            Disagreement::AwayFromRest(y0) => format!(
                "the baseline's episode started {y0:.4} from the rest y = {} its bump started \
                 from, where the loop's setpoint is {}: the device is not at that rest when an \
                 episode starts (a drifting or unsettled process), or reports y otherwise in an \
                 episode than in its bump (docs/WIRE.md, \"What a device must do\"); nothing \
                 written but --record",
                definition.rest[1], definition.setup.test.setpoint
            ),
            Disagreement::Departs(c) => format!(
                "the baseline's episode on the device departs from the identified model's: {}; \
                 the device's scale or units are not the bump test's, or the plant is not what \
                 its record showed; nothing written but --record",
                c.departure()
            ),
        })
    })?;
    let [u_rest, y_rest] = definition.rest;
    let line = format!(
        "verified on the device: the certified baseline's episode costs {:.4} there and {:.4} on \
         the model ({:.2}×, within {MAX_COST_RATIO}×), its y {:.1} % of the setpoint from the \
         model's (RMS, within {:.0} %){}{}",
        checked.mse_device,
        checked.mse_model,
        checked.mse_device / checked.mse_model,
        100.0 * checked.y_departure,
        100.0 * MAX_DEPARTURE,
        if u_rest == 0.0 && y_rest == 0.0 {
            String::new()
        } else {
            format!(
                ", run by the device in deviations from its rest u = {u_rest}, y = {y_rest} \
                 (loop.rest)"
            )
        },
        if checked.switched {
            "; the device's supervisor switched"
        } else {
            ""
        }
    );
    Ok((checked, vec![line]))
}

impl Verification {
    /// The cost and the shape against their bounds, in words.
    pub fn departure(&self) -> String {
        format!(
            "its cost {:.4} against {:.4} ({:.2}×; within {MAX_COST_RATIO}× either way), its y \
             {:.1} % of the setpoint from the model's (RMS; within {:.0} %)",
            self.mse_device,
            self.mse_model,
            self.mse_device / self.mse_model,
            100.0 * self.y_departure,
            100.0 * MAX_DEPARTURE
        )
    }
}

/// How a device's baseline episode disagrees with the model's.
#[derive(Clone, Debug)]
pub enum Disagreement {
    /// `y` at its first sample (a deviation from `[loop] rest`) lies
    /// beyond [`MAX_REST_FRACTION`] of the setpoint from 0.
    AwayFromRest(f64),
    /// Its cost lies beyond [`MAX_COST_RATIO`] of the model's either way,
    /// or its `y` departs from the model's by more than [`MAX_DEPARTURE`].
    Departs(Verification),
}

/// The device's episode of `definition`'s baseline, `on_device`, against
/// the same episode on the loop's model (noise-free): it starts at rest,
/// costs within [`MAX_COST_RATIO`] of the prediction either way, and its
/// `y` follows the model's within [`MAX_DEPARTURE`].
/// `commission` checks its loop file with it before writing, and `tune`
/// every device run's first episode before it tunes.
///
/// # Errors
/// [`Disagreement`], and a model that cannot be simulated.
pub fn agreement(
    definition: &LoopDefinition,
    on_device: &sim::Episode,
) -> std::result::Result<Verification, Disagreement> {
    let on_model = SimulatedRunner::new(&definition.noise_free())
        .and_then(|mut model| model.run_episode(definition.setup.baseline))
        .ok();
    let setpoint = f64::from(definition.setup.test.setpoint);
    // A units or scale check: in a load-weighted episode the weight `β` of
    // the load part (the baseline's step cost over its small load cost)
    // would count a real sensor's noise after the load step `β` times
    // against a noise-free model, so the plain MSE of the errors is
    // compared there (the example heater's 0.32 °C steps cost 2.01× under
    // `load = 1`, for a `y` 0.3 % of the setpoint from the model's).
    let mse = |e: &sim::Episode| match definition.objective {
        None => f64::from(e.metrics.mse),
        // ISE is the unweighted Σe² (SEMANTICS §4), summed as here.
        Some(_) => e.metrics.ise / e.y.len().max(1) as f64,
    };
    let y_departure = on_model.as_ref().map_or(f64::NAN, |m| {
        let n = m.y.len().min(on_device.y.len()).max(1);
        let squares: f64 = (m.y.iter().zip(&on_device.y))
            .map(|(a, b)| (f64::from(*a) - f64::from(*b)).powi(2))
            .sum();
        (squares / n as f64).sqrt() / setpoint.abs()
    });
    let checked = Verification {
        mse_device: mse(on_device),
        mse_model: on_model.as_ref().map_or(f64::NAN, mse),
        y0_device: on_device.y.first().map_or(0.0, |&y| f64::from(y)),
        switched: on_device.record.switched_at.is_some(),
        y_departure,
    };
    if checked.y0_device.abs() > MAX_REST_FRACTION * setpoint.abs() {
        return Err(Disagreement::AwayFromRest(checked.y0_device));
    }
    let ratio = checked.mse_device / checked.mse_model;
    if !(1.0 / MAX_COST_RATIO..=MAX_COST_RATIO).contains(&ratio)
        || !(0.0..=MAX_DEPARTURE).contains(&checked.y_departure)
    {
        return Err(Disagreement::Departs(checked));
    }
    Ok(checked)
}
