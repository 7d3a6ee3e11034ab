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

    /// The switch threshold in force now: `λ·R_bmk`, or the trajectory's
    /// budget of the current segment.
    fn threshold(&self, config: &SupervisorConfig) -> f32;

    /// Sees sample `sample`'s error and its square before it is added to
    /// `RR` (both 0 for a faulted sample); may lower or raise
    /// `active_threshold` while it is finite (armed), and set it to `−∞`
    /// to switch at the next check.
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

    fn threshold(&self, config: &SupervisorConfig) -> f32 {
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
    positive: bool,
    peak: f32,
    /// `[negative, positive]`; 0 before the first.
    last_peaks: [f32; 2],
}

impl PeakWatch {
    const START: Self = Self {
        rises: 0,
        positive: true,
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
        if (error > 0.0) != self.positive && squared_error > config.divergence_level() {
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
        let side = usize::from(self.positive);
        if let (Some(d), Some(last)) = (config.rule().divergence(), self.last_peaks.get_mut(side)) {
            // The peak is past the floor: the half-cycle began past it.
            let held = *last > 0.0 && self.peak >= d.decay() * *last;
            self.rises = if held {
                self.rises.saturating_add(1)
            } else {
                0
            };
            *last = self.peak;
            if self.rises >= d.rises() && active_threshold.is_finite() {
                *active_threshold = f32::NEG_INFINITY;
            }
        }
        self.positive = !self.positive;
        self.peak = 0.0;
    }
}

/// Every rule, with the paper's per-episode cost: 20 bytes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnyRule {
    /// Sample that starts the next segment of the trajectory's budget;
    /// `u32::MAX` when none is watched (no trajectory, the last segment).
    next_boundary: u32,
    /// The current segment.
    segment: u8,
    peaks: PeakWatch,
}

impl AnyRule {
    /// End of segment `k` (exclusive): `⌊(k+1)·T/16⌋`.
    fn segment_end(k: u8, episode_len: u32) -> u32 {
        // (k + 1)·T ≤ 16·2²⁴: no overflow.
        (u32::from(k).saturating_add(1))
            .saturating_mul(episode_len)
            .checked_div(SEGMENTS)
            .unwrap_or(u32::MAX)
    }

    #[cold]
    #[inline(never)]
    fn end_segment(&mut self, config: &SupervisorConfig, active_threshold: &mut f32) {
        self.segment = self.segment.saturating_add(1);
        #[allow(clippy::cast_possible_truncation)] // SEGMENTS = 16
        let last = (SEGMENTS - 1) as u8;
        self.next_boundary = if self.segment < last {
            Self::segment_end(self.segment, config.episode_len())
        } else {
            u32::MAX
        };
        if active_threshold.is_finite() {
            *active_threshold = self.threshold(config);
        }
    }
}

impl RuleState for AnyRule {
    fn new(config: &SupervisorConfig) -> Self {
        Self {
            next_boundary: if config.rule().trajectory().is_some() {
                Self::segment_end(0, config.episode_len())
            } else {
                u32::MAX
            },
            segment: 0,
            peaks: PeakWatch::START,
        }
    }

    fn supports(config: &SupervisorConfig) -> bool {
        config.forgetting().is_none()
    }

    fn threshold(&self, config: &SupervisorConfig) -> f32 {
        match config.rule().trajectory() {
            Some(t) => {
                let fraction = t
                    .fractions()
                    .get(usize::from(self.segment))
                    .copied()
                    .unwrap_or(1.0);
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
        if sample == self.next_boundary {
            self.end_segment(config, active_threshold);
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

    fn threshold(&self, config: &SupervisorConfig) -> f32 {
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
