//! What a supervisor keeps per episode for its [`Rule`]: nothing for the
//! paper's ([`PaperOnly`], so that firmware running only the paper's rule
//! pays no RAM for the others), a segment counter and the oscillation's
//! last peaks for any rule ([`AnyRule`]).

use crate::{Rule, SEGMENTS, SupervisorConfig};
use pid_core::{GainTableView, TableError};

/// The per-episode state of the rules a [`crate::Supervisor`] can run.
pub trait RuleState: Clone + core::fmt::Debug {
    /// The state at the start of an episode of `config`.
    fn new(config: &SupervisorConfig) -> Self;

    /// Whether this state can run `config`'s rule and cost.
    fn supports(config: &SupervisorConfig) -> bool;

    /// Checks a gain table for [`crate::SupervisedPid::load_table`]: every
    /// version ([`GainTableView::new`]) unless the state runs only the
    /// paper's rule.
    ///
    /// # Errors
    /// The reader's first failed check.
    fn read_table(bytes: &[u8]) -> Result<GainTableView<'_>, TableError> {
        GainTableView::new(bytes)
    }

    /// `RR` after a sample of squared error `squared_error`: the paper's
    /// `RR + e²/T`, or the forgetting cost's
    /// `RR + (e² − RR)/τ` ([`SupervisorConfig::with_forgetting`]).
    #[inline(always)]
    fn accumulate(&self, running: f32, squared_error: f32, config: &SupervisorConfig) -> f32 {
        running + squared_error * config.inverse_len()
    }

    /// Sees the sample's setpoint; `true` when the cost must restart (a
    /// forgetting cost and a setpoint other than the last sample's).
    #[inline(always)]
    fn setpoint_changed(&mut self, _setpoint: f32, _config: &SupervisorConfig) -> bool {
        false
    }

    /// The switch threshold in force at sample `sample`: `λ·R_bmk`, or the
    /// trajectory's budget of the sample's segment.
    fn threshold(&self, sample: u32, config: &SupervisorConfig) -> f32;

    /// Sees sample `sample`'s error and its square before it is added to
    /// `RR`; may lower or raise `active_threshold` while it is finite
    /// (armed), and set it to `−∞` to switch at the next check. A faulted
    /// sample is not shown: it trips the switch itself when armed, and as a
    /// zero error it would change nothing here (the budget follows the
    /// sample count, and a zero error neither ends a half-cycle nor raises
    /// a peak).
    fn record(
        &mut self,
        error: f32,
        squared_error: f32,
        sample: u32,
        config: &SupervisorConfig,
        active_threshold: &mut f32,
    );
}

/// The paper's rule only: zero bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PaperOnly;

impl RuleState for PaperOnly {
    fn new(_: &SupervisorConfig) -> Self {
        Self
    }

    fn supports(config: &SupervisorConfig) -> bool {
        matches!(config.rule(), Rule::Paper) && config.forgetting().is_none()
    }

    /// Version 1 tables only ([`GainTableView::paper`]): a table trained
    /// under another rule needs a controller that can enforce it.
    fn read_table(bytes: &[u8]) -> Result<GainTableView<'_>, TableError> {
        GainTableView::paper(bytes)
    }

    fn threshold(&self, _: u32, config: &SupervisorConfig) -> f32 {
        config.threshold()
    }

    #[inline(always)]
    fn record(&mut self, _: f32, _: f32, _: u32, _: &SupervisorConfig, _: &mut f32) {}
}

/// The divergence detector's state: the current half-cycle's sign and
/// peak, the last peak of each sign, and the half-cycles in a row that held.
#[derive(Clone, Copy, Debug, PartialEq)]
struct PeakWatch {
    rises: u8,
    /// The current half-cycle's sign; the first is taken as positive. Kept
    /// as "negative" so that the start is all zeros (flash:
    /// docs/BENCHMARKS.md).
    negative: bool,
    peak: f32,
    /// `[positive, negative]`; 0 before the first.
    last_peaks: [f32; 2],
}

impl PeakWatch {
    const START: Self = Self {
        rises: 0,
        negative: false,
        peak: 0.0,
        last_peaks: [0.0; 2],
    };

    #[inline(always)]
    fn record(
        &mut self,
        error: f32,
        squared_error: f32,
        config: &SupervisorConfig,
        active_threshold: &mut f32,
    ) {
        // A half-cycle ends only when the error is past the floor on the
        // other side: noise below it never flips the sign (hysteresis).
        if (error > 0.0) == self.negative && squared_error > config.divergence_level() {
            self.end_half_cycle(config, active_threshold);
        }
        if squared_error > self.peak {
            self.peak = squared_error;
        }
    }

    /// The error changed sign: the half-cycle that ends is compared with
    /// the last one of its sign.
    #[inline(never)]
    fn end_half_cycle(&mut self, config: &SupervisorConfig, active_threshold: &mut f32) {
        let side = usize::from(self.negative);
        // Called past the floor only, which is +∞ without the detector.
        let (decay, rises) = config.divergence_decay_rises();
        if let Some(last) = self.last_peaks.get_mut(side) {
            // The peak is past the floor: the half-cycle began past it.
            let held = *last > 0.0 && self.peak >= decay * *last;
            self.rises = if held {
                self.rises.saturating_add(1)
            } else {
                0
            };
            *last = self.peak;
            if self.rises >= rises && active_threshold.is_finite() {
                *active_threshold = f32::NEG_INFINITY;
            }
        }
        self.negative = !self.negative;
        self.peak = 0.0;
    }
}

/// Every rule, with the paper's per-episode cost: 20 bytes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnyRule {
    /// First sample past the current segment of the trajectory's budget:
    /// at or after it the budget steps. 0 at the start of an episode (the
    /// first sample finds its segment's end); `u32::MAX` when none is
    /// watched (no trajectory, the last segment).
    next_boundary: u32,
    peaks: PeakWatch,
}

impl AnyRule {
    /// The segment of sample `sample`: `k` with `⌊k·T/16⌋ ≤ sample <
    /// ⌊(k+1)·T/16⌋`, the last for any sample past the episode. Derived
    /// from the count rather than kept, so that samples the state is not
    /// shown (faults) cannot put it behind.
    fn segment(sample: u32, episode_len: u32) -> u32 {
        if sample >= episode_len {
            return SEGMENTS - 1;
        }
        // sample < T ≤ 2²⁴: no wrap.
        sample
            .wrapping_mul(SEGMENTS)
            .wrapping_add(SEGMENTS - 1)
            .checked_div(episode_len)
            .unwrap_or(SEGMENTS - 1)
    }

    #[cold]
    #[inline(never)]
    fn end_segment(&mut self, sample: u32, config: &SupervisorConfig, active_threshold: &mut f32) {
        // A segment is below 16, and (k + 1)·T ≤ 16·2²⁴: no wrap.
        let next = Self::segment(sample, config.episode_len()).wrapping_add(1);
        self.next_boundary = if next < SEGMENTS && config.rule().trajectory().is_some() {
            next.wrapping_mul(config.episode_len()) / SEGMENTS
        } else {
            u32::MAX
        };
        if active_threshold.is_finite() {
            *active_threshold = self.threshold(sample, config);
        }
    }
}

impl RuleState for AnyRule {
    fn new(_: &SupervisorConfig) -> Self {
        Self {
            next_boundary: 0,
            peaks: PeakWatch::START,
        }
    }

    fn supports(config: &SupervisorConfig) -> bool {
        config.forgetting().is_none()
    }

    fn threshold(&self, sample: u32, config: &SupervisorConfig) -> f32 {
        match config.rule().trajectory() {
            Some(t) => {
                let segment = Self::segment(sample, config.episode_len()) as usize;
                let fraction = t.fractions().get(segment).copied().unwrap_or(1.0);
                config.threshold() * fraction
            }
            None => config.threshold(),
        }
    }

    #[inline(always)]
    fn record(
        &mut self,
        error: f32,
        squared_error: f32,
        sample: u32,
        config: &SupervisorConfig,
        active_threshold: &mut f32,
    ) {
        if sample >= self.next_boundary {
            self.end_segment(sample, config, active_threshold);
        }
        self.peaks
            .record(error, squared_error, config, active_threshold);
    }
}

/// Continuous operation ([`SupervisorConfig::with_forgetting`]): the
/// forgetting cost, restarted at a setpoint change, with the paper's
/// threshold and the divergence detector when the rule has it: 20 bytes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Continuous {
    peaks: PeakWatch,
    /// The last sample's setpoint; NaN before the first.
    setpoint: f32,
}

impl RuleState for Continuous {
    fn new(_: &SupervisorConfig) -> Self {
        Self {
            peaks: PeakWatch::START,
            setpoint: f32::NAN,
        }
    }

    fn supports(config: &SupervisorConfig) -> bool {
        config.forgetting().is_some() && config.rule().trajectory().is_none()
    }

    #[inline(always)]
    fn accumulate(&self, running: f32, squared_error: f32, config: &SupervisorConfig) -> f32 {
        running + (squared_error - running) * config.forgetting().unwrap_or(0.0)
    }

    #[inline(always)]
    fn setpoint_changed(&mut self, setpoint: f32, _: &SupervisorConfig) -> bool {
        // The first sample (NaN before it) is no change.
        let changed = setpoint != self.setpoint && !self.setpoint.is_nan();
        self.setpoint = setpoint;
        if changed {
            // A new step: its transient is not an oscillation that held.
            self.peaks = PeakWatch::START;
        }
        changed
    }

    fn threshold(&self, _: u32, config: &SupervisorConfig) -> f32 {
        config.threshold()
    }

    #[inline(always)]
    fn record(
        &mut self,
        error: f32,
        squared_error: f32,
        _: u32,
        config: &SupervisorConfig,
        active_threshold: &mut f32,
    ) {
        self.peaks
            .record(error, squared_error, config, active_threshold);
    }
}
