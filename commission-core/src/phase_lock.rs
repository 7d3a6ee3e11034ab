//! The host's side of the relay: which lead the next run takes, and the
//! ultimate point once the oscillations straddle −180°.

use crate::relay_config::MAX_LEAD;
use crate::{Oscillation, RelayResult};

/// Runs measured at most, each with its own lead.
pub const MAX_TRIALS: u8 = 6;
/// How close to −180° the fundamental's phase must come (radians: 0.5°).
const PHASE_TOLERANCE: f32 = 0.5 * core::f32::consts::PI / 180.0;
/// The first change of lead, in samples.
const FIRST_LEAD_STEP: f32 = 0.5;

/// Locks a relay's oscillation to the phase crossover, one run at a time.
///
/// A relay oscillates near the phase crossover, not at it: a sampled relay
/// switches up to a sample after the crossing, and the switch follows the
/// whole waveform rather than its fundamental, so the fundamental's phase
/// misses −180° by up to ~20° (the oscillation then runs up to a tenth
/// slow or fast). An oscillation's fundamental gives `G(jω)` at its own
/// frequency exactly, so the host runs the relay again with the switch
/// judging the measurement `lead` samples ahead, a lead moved by secant
/// steps until the phase is within 0.5° of −180°, and reads the ultimate
/// point between the oscillations either side.
///
/// ```
/// use commission_core::{Oscillation, PhaseLock};
/// let mut lock = PhaseLock::new(0.0, 0.0);
/// assert_eq!(lock.lead(), 0.0);
/// // An oscillation 0.2° from −180°: locked.
/// let phase = -core::f32::consts::PI + 0.2f32.to_radians();
/// let seen = Oscillation { omega: 0.3, phase, gain: 2.0, lead: 0.0, amplitude: 0.1, window_start: 0, window_len: 42, dead_time_samples: 3.0, settled_by: 100 };
/// let result = lock.add(seen).expect("locked");
/// assert_eq!((result.ultimate_gain, result.trials), (2.0, 1));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseLock {
    centre: f32,
    hysteresis: f32,
    lead: f32,
    // The last two oscillations, and the nearest the crossover with the
    // phase above and below −180°: the ultimate point lies between those.
    trials: [Option<Oscillation>; 2],
    above: Option<Oscillation>,
    below: Option<Oscillation>,
    count: u8,
}

impl PhaseLock {
    /// No oscillation yet, the relay around `centre` with `hysteresis`
    /// (reported with the result).
    pub const fn new(centre: f32, hysteresis: f32) -> Self {
        Self {
            centre,
            hysteresis,
            lead: 0.0,
            trials: [None; 2],
            above: None,
            below: None,
            count: 0,
        }
    }

    /// The lead the next run takes.
    pub const fn lead(&self) -> f32 {
        self.lead
    }

    /// Adds the run's oscillation; the ultimate point when it is locked
    /// (or after [`MAX_TRIALS`] runs, or a gain that is not finite),
    /// `None` while another run is needed at [`lead`](Self::lead).
    pub fn add(&mut self, seen: Oscillation) -> Option<RelayResult> {
        let pi = core::f32::consts::PI;
        let [_, previous] = self.trials;
        self.trials = [previous, Some(seen)];
        let nearer = |kept: Option<Oscillation>| match kept {
            Some(k) if (k.phase + pi).abs() <= (seen.phase + pi).abs() => Some(k),
            _ => Some(seen),
        };
        if seen.phase > -pi {
            self.above = nearer(self.above);
        } else {
            self.below = nearer(self.below);
        }
        self.count = self.count.saturating_add(1);
        let miss = seen.phase + pi;
        if miss.abs() <= PHASE_TOLERANCE || self.count >= MAX_TRIALS || !seen.gain.is_finite() {
            return Some(self.result(seen));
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
        None
    }

    /// The ultimate point: between the nearest oscillations either side of
    /// the crossover when there are both (a sampled relay's period moves in
    /// whole samples, so its phase can jump across −180° rather than reach
    /// it), else on the line through the last two, else the last.
    fn result(&self, last: Oscillation) -> RelayResult {
        let pi = core::f32::consts::PI;
        let between = |a: Oscillation, b: Oscillation, clamp: (f32, f32)| {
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
        // Oscillations lie a few degrees either side of the crossover,
        // where the gain moves by a few per cent: read linearly between.
        let (omega, gain) = match (self.above, self.below, self.trials) {
            _ if (last.phase + pi).abs() <= PHASE_TOLERANCE => (last.omega, last.gain),
            (Some(a), Some(b), _) => between(a, b, (0.0, 1.0)),
            // Read a little beyond the nearer of the last two at most.
            (_, _, [Some(a), Some(b)]) => between(a, b, (-0.5, 1.5)),
            _ => (last.omega, last.gain),
        };
        let tau = core::f32::consts::TAU;
        RelayResult {
            ultimate_gain: gain,
            period_samples: tau / omega,
            oscillation_period_samples: last.window_len as f32
                / crate::oscillation::MEASURED_PERIODS as f32,
            oscillation_gain: last.gain,
            phase_deg: last.phase.to_degrees(),
            lead: last.lead,
            trials: self.count,
            centre: self.centre,
            hysteresis: self.hysteresis,
            amplitude: last.amplitude,
            dead_time_samples: last.dead_time_samples,
            window_start: last.window_start,
            window_len: last.window_len,
        }
    }
}
