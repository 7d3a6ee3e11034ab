//! The running-reward supervisor on its own, without the PID.

use crate::SupervisorError;
use pid_core::{GainTable, Gains};

/// Fixed settings of the supervisor (SPEC §5).
///
/// ```
/// use pid_core::Gains;
/// use supervisor_core::{SupervisorConfig, SupervisorError};
/// let baseline = Gains::new(4.56, 8.85, 5.90)?;
/// let config = SupervisorConfig::new(baseline, 15.0, 1.0, 200)?;
/// assert_eq!(config.threshold(), 15.0);
/// assert_eq!(SupervisorConfig::new(baseline, 15.0, 0.5, 200), Err(SupervisorError::InvalidLambda));
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorConfig {
    baseline: Gains,
    benchmark_mse: f32,
    lambda: f32,
    episode_len: u32,
}

impl SupervisorConfig {
    /// Baseline gains, benchmark `R_bmk` (MSE scale), `λ ≥ 1`, and episode
    /// length `T` for the `1/T` scaling of the running reward.
    ///
    /// # Errors
    /// [`SupervisorError`] naming the bad setting.
    pub fn new(
        baseline: Gains,
        benchmark_mse: f32,
        lambda: f32,
        episode_len: u32,
    ) -> Result<Self, SupervisorError> {
        if !(benchmark_mse.is_finite() && benchmark_mse > 0.0) {
            return Err(SupervisorError::InvalidBenchmark);
        }
        if !(lambda.is_finite() && lambda >= 1.0) {
            return Err(SupervisorError::InvalidLambda);
        }
        if episode_len == 0 {
            return Err(SupervisorError::ZeroEpisodeLength);
        }
        Ok(Self {
            baseline,
            benchmark_mse,
            lambda,
            episode_len,
        })
    }

    /// The settings a gain table was trained with.
    ///
    /// # Errors
    /// Cannot fail for a decoded table (it was validated); kept fallible so
    /// that no invariant is assumed.
    pub fn from_table<const N: usize>(table: &GainTable<N>) -> Result<Self, SupervisorError> {
        let s = table.supervisor();
        Self::new(table.baseline(), s.benchmark_mse, s.lambda, s.episode_len)
    }

    /// The same settings with another benchmark (e.g. measured from a
    /// baseline episode: SPEC §5 `auto`).
    ///
    /// # Errors
    /// [`SupervisorError::InvalidBenchmark`].
    pub fn with_benchmark(self, benchmark_mse: f32) -> Result<Self, SupervisorError> {
        Self::new(self.baseline, benchmark_mse, self.lambda, self.episode_len)
    }

    /// Baseline gains.
    pub const fn baseline(&self) -> Gains {
        self.baseline
    }

    /// Benchmark `R_bmk`.
    pub const fn benchmark_mse(&self) -> f32 {
        self.benchmark_mse
    }

    /// `λ`.
    pub const fn lambda(&self) -> f32 {
        self.lambda
    }

    /// Episode length `T`.
    pub const fn episode_len(&self) -> u32 {
        self.episode_len
    }

    /// Switch threshold `λ·R_bmk`.
    pub fn threshold(&self) -> f32 {
        self.lambda * self.benchmark_mse
    }
}

/// Running reward and latched switch of one episode.
///
/// ```
/// use pid_core::Gains;
/// use supervisor_core::{Supervisor, SupervisorConfig};
/// let config = SupervisorConfig::new(Gains::new(1.0, 0.0, 0.0)?, 1.0, 1.0, 4)?;
/// let mut s = Supervisor::new(config);
/// // errors of 2 add 2²/4 = 1 each
/// assert!(!s.check_before_control()); // sample 0 sees RR_-1 = 0
/// s.record_error(2.0);                 // RR_0 = 1
/// assert!(!s.check_before_control()); // 1 is not > 1
/// s.record_error(2.0);                 // RR_1 = 2
/// assert!(s.check_before_control());  // sample 2 sees 2 > 1: switch
/// assert_eq!(s.switched_at(), Some(2));
/// assert!(!s.check_before_control()); // latched: reported once
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Supervisor {
    config: SupervisorConfig,
    /// `λ·R_bmk` while the check can fire; `+∞` once switched or disabled,
    /// so that the per-sample check is one compare.
    active_threshold: f32,
    inverse_len: f32,
    running_reward: f32,
    sample: u32,
    switched_at: Option<u32>,
    reward_at_switch: Option<f32>,
    enabled: bool,
}

impl Supervisor {
    /// A supervisor at the start of an episode, enabled.
    pub fn new(config: SupervisorConfig) -> Self {
        #[allow(clippy::cast_precision_loss)] // T ≤ 2^24 in any real episode
        let inverse_len = 1.0 / config.episode_len as f32;
        Self {
            config,
            active_threshold: config.threshold(),
            inverse_len,
            running_reward: 0.0,
            sample: 0,
            switched_at: None,
            reward_at_switch: None,
            enabled: true,
        }
    }

    /// Step 2 of SPEC §4, before sample `n`'s control: returns `true` exactly
    /// once per episode, at the first sample whose `RR_{n−1} > λ·R_bmk`.
    // Always inlined: one call site per loop, and the caller's loop keeps
    // the state in registers (measured: docs/BENCHMARKS.md, stability map).
    #[inline(always)]
    pub fn check_before_control(&mut self) -> bool {
        if self.running_reward > self.active_threshold {
            self.switched_at = Some(self.sample);
            self.reward_at_switch = Some(self.running_reward);
            self.active_threshold = f32::INFINITY;
            true
        } else {
            false
        }
    }

    /// Step 4 of SPEC §4: `RR_n = RR_{n−1} + e_n²/T`, and the sample count
    /// moves on.
    // Always inlined: one call site per loop, and the caller's loop keeps
    // the state in registers (measured: docs/BENCHMARKS.md, stability map).
    #[inline(always)]
    pub fn record_error(&mut self, error: f32) {
        self.running_reward += error * error * self.inverse_len;
        self.skip_sample();
    }

    /// Counts a sample that adds nothing to `RR` (a faulted measurement).
    // Always inlined: one call site per loop, and the caller's loop keeps
    // the state in registers (measured: docs/BENCHMARKS.md, stability map).
    #[inline(always)]
    pub fn skip_sample(&mut self) {
        // Wraps after 2³² samples (50 days at 1 kHz) instead of saturating:
        // one instruction instead of five on the per-sample path, and an
        // episode is far shorter than that.
        self.sample = self.sample.wrapping_add(1);
    }

    /// Clears `RR`, the sample count and the latch.
    pub fn start_episode(&mut self) {
        self.running_reward = 0.0;
        self.sample = 0;
        self.switched_at = None;
        self.reward_at_switch = None;
        self.arm();
    }

    fn arm(&mut self) {
        self.active_threshold = if self.enabled && self.switched_at.is_none() {
            self.config.threshold()
        } else {
            f32::INFINITY
        };
    }

    /// Disables (`false`) or enables the check: the paper's "without
    /// supervisor" runs the same loop with the check off.
    pub fn set_enabled(&mut self, enabled: bool) {
        self.enabled = enabled;
        self.arm();
    }

    /// Replaces the benchmark `R_bmk`.
    ///
    /// # Errors
    /// [`SupervisorError::InvalidBenchmark`]; the old benchmark stays.
    pub fn set_benchmark(&mut self, benchmark_mse: f32) -> Result<(), SupervisorError> {
        self.config = self.config.with_benchmark(benchmark_mse)?;
        self.arm();
        Ok(())
    }

    /// Whether the check is enabled.
    pub const fn is_enabled(&self) -> bool {
        self.enabled
    }

    /// The running reward `RR` so far.
    pub const fn running_reward(&self) -> f32 {
        self.running_reward
    }

    /// Samples seen in this episode.
    pub const fn sample(&self) -> u32 {
        self.sample
    }

    /// Sample of the switch, if any.
    pub const fn switched_at(&self) -> Option<u32> {
        self.switched_at
    }

    /// `RR` that triggered the switch, if any.
    pub const fn reward_at_switch(&self) -> Option<f32> {
        self.reward_at_switch
    }

    /// The settings.
    pub const fn config(&self) -> &SupervisorConfig {
        &self.config
    }
}
