//! What a supervisor keeps per episode for its [`Rule`]: nothing for the
//! paper's ([`PaperOnly`], so that firmware running only the paper's rule
//! pays no RAM for the others), a segment counter and the oscillation's
//! last peaks for any rule ([`AnyRule`]).

use crate::{Rule, SEGMENTS, SupervisorConfig};

/// The per-episode state of the rules a [`crate::Supervisor`] can run.
pub trait RuleState: Clone + core::fmt::Debug {
    /// The state at the start of an episode of `config`.
    fn new(config: &SupervisorConfig) -> Self;

    /// Whether this state can run `rule`.
    fn supports(rule: &Rule) -> bool;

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

    fn supports(rule: &Rule) -> bool {
        matches!(rule, Rule::Paper)
    }

    fn threshold(&self, config: &SupervisorConfig) -> f32 {
        config.threshold()
    }

    #[inline(always)]
    fn record(&mut self, _: f32, _: f32, _: u32, _: &SupervisorConfig, _: &mut f32) {}
}

/// Every rule: 20 bytes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnyRule {
    /// Sample that starts the next segment of the trajectory's budget;
    /// `u32::MAX` when none is watched (no trajectory, the last segment).
    next_boundary: u32,
    /// The current segment.
    segment: u8,
    /// Half-cycles in a row whose peak did not decay.
    rises: u8,
    /// Sign of the current half-cycle's error.
    positive: bool,
    /// Largest squared error of the current half-cycle.
    peak: f32,
    /// The last squared peak of each sign (`[negative, positive]`); 0
    /// before the first.
    last_peaks: [f32; 2],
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

    /// The error changed sign: the half-cycle that ends is compared with
    /// the last one of its sign.
    #[inline(never)]
    fn end_half_cycle(&mut self, config: &SupervisorConfig, active_threshold: &mut f32) {
        let side = usize::from(self.positive);
        if let (Some(d), Some(last)) = (config.rule().divergence(), self.last_peaks.get_mut(side)) {
            let held = *last > 0.0
                && self.peak >= d.decay() * *last
                && self.peak > d.floor() * config.threshold();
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

impl RuleState for AnyRule {
    fn new(config: &SupervisorConfig) -> Self {
        Self {
            next_boundary: if config.rule().trajectory().is_some() {
                Self::segment_end(0, config.episode_len())
            } else {
                u32::MAX
            },
            segment: 0,
            rises: 0,
            positive: true,
            peak: 0.0,
            last_peaks: [0.0; 2],
        }
    }

    fn supports(_: &Rule) -> bool {
        true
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
        // A zero error belongs to neither side and ends no half-cycle.
        if (error > 0.0) != self.positive && error != 0.0 {
            self.end_half_cycle(config, active_threshold);
        }
        if squared_error > self.peak {
            self.peak = squared_error;
        }
    }
}
