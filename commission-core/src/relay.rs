//! The relay experiment, one call per sample.

use crate::math;
use crate::relay_config::HYSTERESIS_SIGMAS;
use crate::{Abort, Progress, RelayConfig, RelayResult, Ring, Sample};

/// Consecutive periods that must agree before the oscillation counts as
/// settled; the last [`MEASURED_PERIODS`] of them are measured.
const AGREEING_PERIODS: usize = 3;
/// Periods the result is computed over.
const MEASURED_PERIODS: u32 = 2;
/// Periods dropped at the start: the first carries the transient from rest.
const SKIPPED_PERIODS: u32 = 1;
/// How far agreeing periods may differ: this fraction of a period plus one
/// sample (a sampled relay's switches fall on samples).
const PERIOD_TOLERANCE: f32 = 0.05;
/// How far agreeing peak-to-peak amplitudes may differ, as a fraction.
const AMPLITUDE_TOLERANCE: f32 = 0.1;
/// How close to −180° the fundamental's phase must come (radians: 0.5°).
const PHASE_TOLERANCE: f32 = 0.5 * core::f32::consts::PI / 180.0;
/// Settled oscillations measured at most, each with its own lead.
pub const MAX_TRIALS: u8 = 6;
/// The first change of lead, in samples.
const FIRST_LEAD_STEP: f32 = 0.5;
/// The lead stays within this many samples either way.
const MAX_LEAD: f32 = 2.0;

/// One settled oscillation: its frequency (rad/sample), the phase of
/// `Y₁/U₁` (rad, in `(−2π, 0]`) and `|U₁/Y₁|` (the proportional gain that
/// would close the loop there), and the lead it ran with.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Trial {
    omega: f32,
    phase: f32,
    gain: f32,
    lead: f32,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Listening,
    Oscillating,
}

/// A relay experiment recording its last samples into buffers the caller
/// lends (the measured window must fit: two periods).
///
/// Each [`update`](Self::update) takes the sample's measurement and gives
/// the output to apply, finite and within the limits whatever the
/// measurement; once it has ended or aborted, the output is the rest value.
#[derive(Debug)]
pub struct Relay<'a> {
    config: &'a RelayConfig,
    phase: Phase,
    samples: u32,
    // The listening phase's running mean and sum of squares (Welford).
    mean: f32,
    squares: f32,
    centre: f32,
    hysteresis: f32,
    high: bool,
    previous: f32,
    // How far ahead (samples) the switch judges the measurement, and the
    // oscillations measured so far (the last two).
    lead: f32,
    trials: [Option<Trial>; 2],
    trial_count: u8,
    // The trials nearest the crossover with the phase above and below
    // −180°: the ultimate point lies between them.
    above: Option<Trial>,
    below: Option<Trial>,
    // Samples of the last switches up, newest last, and how many so far.
    ups: [u32; AGREEING_PERIODS + 1],
    up_count: u32,
    // Peak-to-peak of the periods ending at those switches.
    spans: [f32; AGREEING_PERIODS],
    period_max: f32,
    period_min: f32,
    record: Ring<'a>,
    outcome: Option<Progress<RelayResult>>,
}

/// `phase` moved by whole turns into `(top − turn, top]`.
fn wrap_below(mut phase: f32, top: f32, turn: f32) -> f32 {
    // Bounded: atan2 differences lie within two turns of `top`.
    for _ in 0..4 {
        if phase > top {
            phase -= turn;
        } else if phase <= top - turn {
            phase += turn;
        }
    }
    phase
}

impl<'a> Relay<'a> {
    /// A relay experiment of `config`, not started, recording into `y` and
    /// `u`.
    pub fn new(config: &'a RelayConfig, y: &'a mut [f32], u: &'a mut [f32]) -> Self {
        Self {
            config,
            phase: Phase::Listening,
            samples: 0,
            mean: 0.0,
            squares: 0.0,
            centre: 0.0,
            hysteresis: 0.0,
            high: true,
            previous: 0.0,
            lead: 0.0,
            trials: [None; 2],
            trial_count: 0,
            above: None,
            below: None,
            ups: [0; AGREEING_PERIODS + 1],
            up_count: 0,
            spans: [0.0; AGREEING_PERIODS],
            period_max: f32::NEG_INFINITY,
            period_min: f32::INFINITY,
            record: Ring::new(y, u),
            outcome: None,
        }
    }

    /// The samples recorded since the relay started switching (as many as
    /// the buffers hold): `(y, u)`, oldest first. After [`Progress::Done`],
    /// the window the result was computed over ends at the last sample.
    pub const fn record(&self) -> &Ring<'a> {
        &self.record
    }

    /// One sample: `measurement` is `y_n`; the output is `u_n`.
    pub fn update(&mut self, measurement: f32) -> Sample<RelayResult> {
        if let Some(progress) = self.outcome {
            return self.rest(progress);
        }
        let config = self.config;
        if !measurement.is_finite() {
            return self.finish(Progress::Aborted(Abort::NonFinite));
        }
        let [low, high] = config.safety_band();
        if !(low..=high).contains(&measurement) {
            return self.finish(Progress::Aborted(Abort::OutOfBand));
        }
        if self.samples >= config.budget() {
            return self.finish(Progress::Aborted(Abort::NotSettled));
        }
        self.samples = self.samples.saturating_add(1);
        match self.phase {
            Phase::Listening => self.listen(measurement),
            Phase::Oscillating => self.oscillate(measurement),
        }
    }

    fn listen(&mut self, y: f32) -> Sample<RelayResult> {
        let settle = self.config.settle();
        if self.samples <= settle {
            return Sample {
                output: self.config.bias(),
                progress: Progress::Running,
            };
        }
        let heard = self.samples.saturating_sub(settle);
        let n = heard as f32;
        let delta = y - self.mean;
        self.mean += delta / n;
        self.squares += delta * (y - self.mean);
        if heard < self.config.listen().max(1) {
            return Sample {
                output: self.config.bias(),
                progress: Progress::Running,
            };
        }
        self.centre = self.mean;
        let spread = if heard > 1 {
            math::sqrt(self.squares / (n - 1.0))
        } else {
            0.0
        };
        self.hysteresis = self
            .config
            .hysteresis()
            .unwrap_or(HYSTERESIS_SIGMAS * spread);
        self.phase = Phase::Oscillating;
        self.previous = y;
        // The first switch: up, so the measurement moves away from rest.
        self.high = true;
        let output = self.output();
        self.record.push(y, output);
        Sample {
            output,
            progress: Progress::Running,
        }
    }

    fn output(&self) -> f32 {
        let c = self.config;
        let u = if self.high {
            c.bias() + c.amplitude()
        } else {
            c.bias() - c.amplitude()
        };
        // Checked at configuration; the clamp keeps rounding inside.
        c.limits().clamp(u)
    }

    fn oscillate(&mut self, y: f32) -> Sample<RelayResult> {
        // Above the operating point by more than the hysteresis: the
        // measurement rose, so the relay goes low (high for a reverse-acting
        // process).
        // Judged on the measurement `lead` samples ahead (see
        // `measured`): 0 at first.
        let ahead = y + self.lead * (y - self.previous);
        self.previous = y;
        let above = ahead > self.centre + self.hysteresis;
        let below = ahead < self.centre - self.hysteresis;
        let (to_low, to_high) = if self.config.is_reverse_acting() {
            (below, above)
        } else {
            (above, below)
        };
        self.period_max = self.period_max.max(y);
        self.period_min = self.period_min.min(y);
        let mut switched_up = false;
        if self.high && to_low {
            self.high = false;
        } else if !self.high && to_high {
            self.high = true;
            switched_up = true;
        }
        let output = self.output();
        self.record.push(y, output);
        if switched_up && let Some(result) = self.period_ended() {
            return self.finish(result);
        }
        Sample {
            output,
            progress: Progress::Running,
        }
    }

    /// A period ended at this sample (a switch up): keeps its length and
    /// span, and says whether the last periods agree.
    fn period_ended(&mut self) -> Option<Progress<RelayResult>> {
        let now = self.samples;
        // Shifted by hand: `rotate_left` on these small arrays costs the
        // image a generic rotation and `memmove` (1.8 KB).
        let [_, a, b, c] = self.ups;
        self.ups = [a, b, c, now];
        self.up_count = self.up_count.saturating_add(1);
        let [_, a, b] = self.spans;
        self.spans = [a, b, self.period_max - self.period_min];
        self.period_max = f32::NEG_INFINITY;
        self.period_min = f32::INFINITY;
        // Up switches: the first starts period 1; the transient's periods
        // are skipped, then AGREEING_PERIODS complete periods are needed.
        let needed = SKIPPED_PERIODS
            .saturating_add(AGREEING_PERIODS as u32)
            .saturating_add(1);
        if self.up_count < needed {
            return None;
        }
        // Pairs of consecutive periods must agree: a sampled relay's period
        // can alternate between two sample counts (7, 9, 7, 9), a pattern
        // that repeats every two periods, which is what is measured.
        let [u0, u1, u2, u3] = self.ups;
        let (first, second) = (u2.saturating_sub(u0) as f32, u3.saturating_sub(u1) as f32);
        let [s1, s2, s3] = self.spans;
        let (span_a, span_b) = (s1.max(s2), s2.max(s3));
        let periods_agree = (first - second).abs() <= PERIOD_TOLERANCE * first.max(second) + 1.0;
        let spans_agree = (span_a - span_b).abs() <= AMPLITUDE_TOLERANCE * span_a.max(span_b);
        if !periods_agree || !spans_agree {
            return None;
        }
        let start = self
            .ups
            .len()
            .checked_sub(MEASURED_PERIODS as usize)
            .and_then(|i| i.checked_sub(1))
            .and_then(|i| self.ups.get(i))
            .copied()?;
        let len = now.saturating_sub(start);
        if len as usize > self.record.len() {
            return Some(Progress::Aborted(Abort::RecordTooShort));
        }
        self.measured(start, len)
    }

    /// A settled oscillation over the window of `len` samples from `start`.
    ///
    /// A relay oscillates near the phase crossover, not at it: a sampled
    /// relay switches up to a sample after the crossing, and the switch
    /// follows the whole waveform rather than its fundamental, so the
    /// fundamental's phase misses −180° by up to ~20° (the oscillation
    /// then runs up to a tenth slow or fast). The window's fundamental
    /// gives `G(jω)` at the oscillation's own frequency exactly, so the
    /// relay locks its phase: it judges the measurement `lead` samples
    /// ahead, a lead moved by secant steps until the fundamental's phase is
    /// within [`PHASE_TOLERANCE`] of −180°, and the ultimate point is read
    /// on the line through the last two oscillations — two points a few
    /// degrees either side of the crossover.
    fn measured(&mut self, start: u32, len: u32) -> Option<Progress<RelayResult>> {
        let (y1, u1) = self.harmonic(len);
        let pi = core::f32::consts::PI;
        let tau = core::f32::consts::TAU;
        // The phase of Y₁/U₁ is that of Y₁·conj(U₁); the gain |U₁|/|Y₁| is
        // read with the four parts scaled to at most 1, so that their
        // squares neither overflow nor vanish.
        let mut phase = math::atan2(y1[1] * u1[0] - y1[0] * u1[1], y1[0] * u1[0] + y1[1] * u1[1]);
        let scale = y1[0]
            .abs()
            .max(y1[1].abs())
            .max(u1[0].abs())
            .max(u1[1].abs());
        let squared =
            |z: [f32; 2]| (z[0] / scale) * (z[0] / scale) + (z[1] / scale) * (z[1] / scale);
        if self.config.is_reverse_acting() {
            // The relay sees −G.
            phase -= pi;
        }
        let trial = Trial {
            omega: tau * MEASURED_PERIODS as f32 / len as f32,
            phase: wrap_below(phase, 0.0, tau),
            gain: math::sqrt(squared(u1) / squared(y1)),
            lead: self.lead,
        };
        let [_, previous] = self.trials;
        self.trials = [previous, Some(trial)];
        let nearer = |kept: Option<Trial>| match kept {
            Some(k)
                if (k.phase + core::f32::consts::PI).abs()
                    <= (trial.phase + core::f32::consts::PI).abs() =>
            {
                Some(k)
            }
            _ => Some(trial),
        };
        if trial.phase > -core::f32::consts::PI {
            self.above = nearer(self.above);
        } else {
            self.below = nearer(self.below);
        }
        self.trial_count = self.trial_count.saturating_add(1);
        let miss = trial.phase + pi;
        let done = miss.abs() <= PHASE_TOLERANCE || self.trial_count >= MAX_TRIALS;
        if done || !trial.gain.is_finite() {
            return Some(Progress::Done(self.result(start, len, trial)));
        }
        // The next lead: a first step towards the crossover (a phase above
        // −180° is too slow: more lead), then secant steps.
        let next = match self.trials {
            [Some(a), Some(b)] if (b.phase - a.phase).abs() > 1e-6 => {
                b.lead - (b.phase + pi) * (b.lead - a.lead) / (b.phase - a.phase)
            }
            _ => self.lead + FIRST_LEAD_STEP * if miss > 0.0 { 1.0 } else { -1.0 },
        };
        self.lead = next.clamp(-MAX_LEAD, MAX_LEAD);
        // The oscillation settles again under the new lead.
        self.up_count = 0;
        None
    }

    /// The ultimate point: between the nearest trials either side of the
    /// crossover when there are both (a sampled relay's period moves in
    /// whole samples, so its phase can jump across −180° rather than reach
    /// it), else on the line through the last two, else the last.
    fn result(&self, start: u32, len: u32, last: Trial) -> RelayResult {
        let pi = core::f32::consts::PI;
        let between = |a: Trial, b: Trial, clamp: (f32, f32)| {
            if (b.phase - a.phase).abs() > 1e-6 {
                let t = ((-pi - a.phase) / (b.phase - a.phase)).clamp(clamp.0, clamp.1);
                (
                    a.omega + t * (b.omega - a.omega),
                    a.gain + t * (b.gain - a.gain),
                )
            } else {
                (b.omega, b.gain)
            }
        };
        // Trials lie a few degrees either side of the crossover, where the
        // gain moves by a few per cent: read linearly between them.
        let (omega, gain) = match (self.above, self.below, self.trials) {
            _ if (last.phase + pi).abs() <= PHASE_TOLERANCE => (last.omega, last.gain),
            (Some(a), Some(b), _) => between(a, b, (0.0, 1.0)),
            // Read a little beyond the nearer of the last two at most.
            (_, _, [Some(a), Some(b)]) => between(a, b, (-0.5, 1.5)),
            _ => (last.omega, last.gain),
        };
        let (mut max, mut min) = (f32::NEG_INFINITY, f32::INFINITY);
        let written = self.record.written();
        for i in written.saturating_sub(len as usize)..written {
            if let Some((y, _)) = self.record.get(i) {
                max = max.max(y);
                min = min.min(y);
            }
        }
        let tau = core::f32::consts::TAU;
        RelayResult {
            ultimate_gain: gain,
            period_samples: tau / omega,
            oscillation_period_samples: len as f32 / MEASURED_PERIODS as f32,
            oscillation_gain: last.gain,
            phase_deg: last.phase.to_degrees(),
            lead: last.lead,
            trials: self.trial_count,
            centre: self.centre,
            hysteresis: self.hysteresis,
            amplitude: 0.5 * (max - min),
            window_start: start,
            window_len: len,
        }
    }

    /// The fundamental of the window's `y` and `u`: `(Y₁, U₁)` as complex
    /// sums over the `len` samples ending at the last sample.
    fn harmonic(&self, len: u32) -> ([f32; 2], [f32; 2]) {
        let written = self.record.written();
        let first = written.saturating_sub(len as usize);
        let omega = core::f32::consts::TAU * MEASURED_PERIODS as f32 / len as f32;
        // `e^{−iωk}` by rotation, one sine and cosine in all (ω ≤ π: a
        // period lasts two samples at least); pulled back onto the unit
        // circle at each step, so that its length stays 1 to an ulp.
        let (step_sin, step_cos) = math::sin_cos(omega);
        let (mut cos, mut sin) = (1.0f32, 0.0f32);
        let (mut y_sum, mut u_sum) = ([0.0f32; 2], [0.0f32; 2]);
        for i in first..written {
            if let Some((y, u)) = self.record.get(i) {
                // A whole number of periods: the means fall out of the sums.
                y_sum[0] += y * cos;
                y_sum[1] -= y * sin;
                u_sum[0] += u * cos;
                u_sum[1] -= u * sin;
            }
            (cos, sin) = (
                cos * step_cos - sin * step_sin,
                sin * step_cos + cos * step_sin,
            );
            let pull = 1.5 - 0.5 * (cos * cos + sin * sin);
            (cos, sin) = (cos * pull, sin * pull);
        }
        (y_sum, u_sum)
    }

    fn finish(&mut self, progress: Progress<RelayResult>) -> Sample<RelayResult> {
        // From now on every sample is the rest output with this progress.
        self.outcome = Some(progress);
        self.rest(progress)
    }

    fn rest(&self, progress: Progress<RelayResult>) -> Sample<RelayResult> {
        Sample {
            output: self.config.rest_output(),
            progress,
        }
    }
}
