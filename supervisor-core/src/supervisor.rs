//! The running-reward supervisor on its own, without the PID.

use crate::{Divergence, MIN_RULE_EPISODE_LEN, PaperOnly, Rule, RuleState, SupervisorError};
use core::num::NonZeroU32;
use pid_core::{GainTableView, Gains, MAX_EPISODE_LEN};

/// Fixed settings of the supervisor (SEMANTICS §5). Like [`pid_core::PidConfig`]
/// it is borrowed by the controllers that use it and `const`-constructible.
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
    /// `λ·R_bmk`.
    threshold: f32,
    /// `1/T`: the running reward adds `e²·(1/T)`, a multiplication.
    inverse_len: f32,
    rule: Rule,
    bumpless_switch: bool,
    /// `1/τ` of a running cost that forgets; 0: the paper's `Σe²/T`.
    forgetting: f32,
    /// The divergence detector's floor on `e²`, `floor·λ·R_bmk`; `+∞`
    /// without the detector, whose settings below are then unused.
    divergence_level: f32,
    /// The detector's decay and rises, copied out of the rule so that the
    /// detector reads them without matching it (flash: docs/BENCHMARKS.md).
    divergence_decay: f32,
    divergence_rises: u8,
    /// First sample whose squared error is weighed by `late_weight`
    /// ([`SupervisorConfig::with_cost_weight`]); `u32::MAX`: none.
    #[cfg(feature = "weighted-cost")]
    weighted_from: u32,
    /// The weight of the squared errors from `weighted_from` on.
    #[cfg(feature = "weighted-cost")]
    late_weight: f32,
}

impl SupervisorConfig {
    /// Baseline gains, benchmark `R_bmk` (MSE scale), `λ ≥ 1`, and episode
    /// length `T` for the `1/T` scaling of the running reward.
    ///
    /// # Errors
    /// [`SupervisorError`] naming the bad setting.
    pub const fn new(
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
        if episode_len == 0 || episode_len > MAX_EPISODE_LEN {
            return Err(SupervisorError::InvalidEpisodeLength);
        }
        let threshold = lambda * benchmark_mse;
        if !threshold.is_finite() {
            return Err(SupervisorError::InvalidBenchmark);
        }
        #[allow(clippy::cast_precision_loss)] // T ≤ 2^24: exact in f32
        let inverse_len = 1.0 / episode_len as f32;
        Ok(Self {
            baseline,
            benchmark_mse,
            lambda,
            episode_len,
            threshold,
            inverse_len,
            rule: Rule::Paper,
            bumpless_switch: false,
            forgetting: 0.0,
            divergence_level: f32::INFINITY,
            divergence_decay: Divergence::DEFAULT.decay(),
            divergence_rises: Divergence::DEFAULT.rises(),
            #[cfg(feature = "weighted-cost")]
            weighted_from: u32::MAX,
            #[cfg(feature = "weighted-cost")]
            late_weight: 1.0,
        })
    }

    /// The same settings with the squared errors from sample `from` on
    /// weighed by `weight` in the running cost: `RR_n = RR_{n−1} +
    /// w_n·e_n²/T` with `w_n = 1` before `from` and `weight` from it. An
    /// episode of a setpoint step and then a load step weighs its two
    /// parts as the loop's `[objective]` says (SEMANTICS §4), and the
    /// supervisor watches the cost the tuner learns from. Feature
    /// `weighted-cost`; without it an image carries no code for it.
    ///
    /// ```
    /// use pid_core::Gains;
    /// use supervisor_core::{Supervisor, SupervisorConfig};
    /// let c = SupervisorConfig::new(Gains::new(1.0, 0.0, 0.0)?, 10.0, 1.0, 4)?
    ///     .with_cost_weight(2, 3.0)?;
    /// let mut s: Supervisor = Supervisor::new(&c)?;
    /// for _ in 0..4 {
    ///     s.record_error(2.0); // e²/T = 1, weighed 1, 1, 3, 3
    /// }
    /// assert_eq!(s.running_reward(), 8.0);
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`SupervisorError::InvalidCostWeight`]: `weight` is not finite and
    /// above zero.
    #[cfg(feature = "weighted-cost")]
    pub const fn with_cost_weight(self, from: u32, weight: f32) -> Result<Self, SupervisorError> {
        if !(weight.is_finite() && weight > 0.0) {
            return Err(SupervisorError::InvalidCostWeight);
        }
        Ok(Self {
            weighted_from: from,
            late_weight: weight,
            ..self
        })
    }

    /// The weight of sample `sample`'s squared error in the running cost
    /// ([`Self::with_cost_weight`]).
    #[cfg(feature = "weighted-cost")]
    #[inline(always)]
    pub const fn cost_weight(&self, sample: u32) -> f32 {
        if sample >= self.weighted_from {
            self.late_weight
        } else {
            1.0
        }
    }

    /// The same settings under another switch rule (the paper's by
    /// default).
    ///
    /// ```
    /// use pid_core::Gains;
    /// use supervisor_core::{Divergence, Rule, SupervisorConfig, SupervisorError};
    /// let baseline = Gains::new(4.56, 8.85, 5.90)?;
    /// let paper = SupervisorConfig::new(baseline, 15.0, 1.0, 200)?;
    /// let watched = paper.with_rule(Rule::Divergence(Divergence::DEFAULT))?;
    /// assert_eq!(watched.rule().name(), "divergence");
    /// let short = SupervisorConfig::new(baseline, 15.0, 1.0, 20)?;
    /// assert_eq!(short.with_rule(Rule::Divergence(Divergence::DEFAULT)),
    ///     Err(SupervisorError::EpisodeTooShortForRule));
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`SupervisorError::EpisodeTooShortForRule`]: a rule other than the
    /// paper's needs `T ≥ 32` (two samples per segment).
    pub const fn with_rule(self, rule: Rule) -> Result<Self, SupervisorError> {
        if !matches!(rule, Rule::Paper) && self.episode_len < MIN_RULE_EPISODE_LEN {
            return Err(SupervisorError::EpisodeTooShortForRule);
        }
        if self.forgetting > 0.0 && rule.trajectory().is_some() {
            return Err(SupervisorError::InvalidForgetting);
        }
        let (divergence, divergence_level) = match rule.divergence() {
            Some(d) => (*d, d.floor() * self.threshold),
            None => (Divergence::DEFAULT, f32::INFINITY),
        };
        Ok(Self {
            rule,
            divergence_level,
            divergence_decay: divergence.decay(),
            divergence_rises: divergence.rises(),
            ..self
        })
    }

    /// The switch rule.
    pub const fn rule(&self) -> &Rule {
        &self.rule
    }

    /// The same settings with the switch to the baseline bumpless (the
    /// output continues from the explored gains' last one) or not (the
    /// paper's: the integral term carries over, proportional and derivative
    /// terms jump to the baseline's).
    ///
    /// ```
    /// use pid_core::Gains;
    /// use supervisor_core::SupervisorConfig;
    /// let c = SupervisorConfig::new(Gains::new(1.0, 0.0, 0.0)?, 1.0, 1.0, 4)?;
    /// assert!(c.with_bumpless_switch(true).bumpless_switch());
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    pub const fn with_bumpless_switch(self, bumpless: bool) -> Self {
        Self {
            bumpless_switch: bumpless,
            ..self
        }
    }

    /// Whether the switch to the baseline is bumpless.
    pub const fn bumpless_switch(&self) -> bool {
        self.bumpless_switch
    }

    /// The same settings for continuous operation: the running cost
    /// forgets, `RR_n = RR_{n−1} + (e_n² − RR_{n−1})/τ` with a time
    /// constant of `time_constant` samples — an exponentially weighted
    /// mean square error on the scale of `R_bmk` — and restarts from 0 when
    /// the setpoint changes. For firmware that runs for months without
    /// episodes, where `Σe²/T` would only grow; tuning runs keep the
    /// paper's per-episode cost. Needs the [`crate::Continuous`] rule
    /// state, and a rule without a trajectory (there are no episodes to
    /// follow).
    ///
    /// ```
    /// use pid_core::Gains;
    /// use supervisor_core::{Continuous, Supervisor, SupervisorConfig};
    /// let c = SupervisorConfig::new(Gains::new(1.0, 0.0, 0.0)?, 1.0, 1.0, 200)?
    ///     .with_forgetting(100)?;
    /// let mut s: Supervisor<'_, Continuous> = Supervisor::with_rule_state(&c)?;
    /// for _ in 0..10_000 {
    ///     s.record_sample(2.0, 0.5); // e² = 0.25 for ever: RR settles at 0.25
    /// }
    /// assert!((s.running_reward() - 0.25).abs() < 1e-4);
    /// assert!(!s.check_before_control());
    /// s.record_sample(3.0, 0.5); // a new setpoint: the cost restarts
    /// assert!((s.running_reward() - 0.0025).abs() < 1e-6);
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`SupervisorError::InvalidForgetting`]: `time_constant` is 0 or
    /// above [`pid_core::MAX_EPISODE_LEN`], or the rule has a trajectory.
    pub const fn with_forgetting(self, time_constant: u32) -> Result<Self, SupervisorError> {
        if time_constant == 0 || time_constant > MAX_EPISODE_LEN || self.rule.trajectory().is_some()
        {
            return Err(SupervisorError::InvalidForgetting);
        }
        #[allow(clippy::cast_precision_loss)] // ≤ 2^24: exact in f32
        let forgetting = 1.0 / time_constant as f32;
        Ok(Self { forgetting, ..self })
    }

    /// `1/τ` of the forgetting running cost, `None` for the paper's.
    pub fn forgetting(&self) -> Option<f32> {
        (self.forgetting > 0.0).then_some(self.forgetting)
    }

    /// The divergence detector's floor on `e²` (`+∞` without it): a
    /// half-cycle of the error begins only past it.
    pub(crate) const fn divergence_level(&self) -> f32 {
        self.divergence_level
    }

    /// The divergence detector's decay and rises (unused without it).
    pub(crate) const fn divergence_decay_rises(&self) -> (f32, u8) {
        (self.divergence_decay, self.divergence_rises)
    }

    /// `1/T`, the paper's running-cost weight.
    pub(crate) const fn inverse_len(&self) -> f32 {
        self.inverse_len
    }

    /// The settings a gain table was trained with.
    ///
    /// # Errors
    /// Cannot fail for a checked table; kept fallible so that no invariant
    /// is assumed.
    pub fn from_table(table: &GainTableView<'_>) -> Result<Self, SupervisorError> {
        let s = table.supervisor();
        Self::new(table.baseline(), s.benchmark_mse, s.lambda, s.episode_len)?
            .with_rule(Rule::from_settings(&table.rule())?)
    }

    /// The same settings with another benchmark (e.g. measured from a
    /// baseline episode: SEMANTICS §5 `auto`).
    ///
    /// # Errors
    /// [`SupervisorError::InvalidBenchmark`].
    pub const fn with_benchmark(self, benchmark_mse: f32) -> Result<Self, SupervisorError> {
        match Self::new(self.baseline, benchmark_mse, self.lambda, self.episode_len) {
            Ok(config) => match config.with_rule(self.rule) {
                Ok(config) => Ok(Self {
                    bumpless_switch: self.bumpless_switch,
                    forgetting: self.forgetting,
                    #[cfg(feature = "weighted-cost")]
                    weighted_from: self.weighted_from,
                    #[cfg(feature = "weighted-cost")]
                    late_weight: self.late_weight,
                    ..config
                }),
                Err(e) => Err(e),
            },
            Err(e) => Err(e),
        }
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
    pub const fn threshold(&self) -> f32 {
        self.threshold
    }
}

/// Running reward and latched switch of one episode. Borrows its
/// [`SupervisorConfig`]; 28 bytes on a 32-bit MCU for the paper's rule
/// ([`PaperOnly`]), 20 more for [`crate::AnyRule`].
///
/// ```
/// use pid_core::Gains;
/// use supervisor_core::{Supervisor, SupervisorConfig};
/// let config = SupervisorConfig::new(Gains::new(1.0, 0.0, 0.0)?, 1.0, 1.0, 4)?;
/// let mut s: Supervisor = Supervisor::new(&config)?;
/// // errors of 2 add 2²/4 = 1 each
/// assert!(!s.check_before_control()); // sample 0 sees RR_-1 = 0
/// s.record_error(2.0);                 // RR_0 = 1
/// assert!(!s.check_before_control()); // 1 is not > 1
/// s.record_error(2.0);                 // RR_1 = 2
/// assert!(s.check_before_control());  // sample 2 sees 2 > 1: switch
/// assert_eq!(s.switched_at(), Some(2));
/// assert_eq!(s.reward_at_switch(), Some(2.0));
/// assert!(!s.check_before_control()); // latched: reported once
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Supervisor<'a, S: RuleState = PaperOnly> {
    config: &'a SupervisorConfig,
    rule: S,
    running_reward: f32,
    /// `λ·R_bmk` while the check can fire; `+∞` once switched or disabled,
    /// so that the per-sample check is one compare.
    active_threshold: f32,
    sample: u32,
    /// Never 0: sample 0 sees `RR_{−1} = 0`, which no threshold is below.
    switched_at: Option<NonZeroU32>,
    /// Meaningful only when `switched_at` is set (an `Option<f32>` would
    /// take 8 bytes).
    reward_at_switch: f32,
    /// Faulted samples of the episode; `u16` so that it shares a word with
    /// `enabled`.
    faults: u16,
    enabled: bool,
}

impl<'a> Supervisor<'a> {
    /// A supervisor at the start of an episode, enabled, running the
    /// paper's rule.
    ///
    /// # Errors
    /// [`SupervisorError::UnsupportedRule`]: the configuration's rule is
    /// not the paper's ([`Supervisor::with_rule_state`]).
    pub fn new(config: &'a SupervisorConfig) -> Result<Self, SupervisorError> {
        Self::with_rule_state(config)
    }
}

impl<'a, S: RuleState> Supervisor<'a, S> {
    /// A supervisor at the start of an episode, enabled, keeping `S` for
    /// its rule.
    ///
    /// # Errors
    /// [`SupervisorError::UnsupportedRule`]: `S` cannot run the
    /// configuration's rule.
    pub fn with_rule_state(config: &'a SupervisorConfig) -> Result<Self, SupervisorError> {
        if !S::supports(config) {
            return Err(SupervisorError::UnsupportedRule);
        }
        let rule = S::new(config);
        Ok(Self {
            active_threshold: rule.threshold(0, config),
            rule,
            config,
            running_reward: 0.0,
            sample: 0,
            switched_at: None,
            reward_at_switch: 0.0,
            faults: 0,
            enabled: true,
        })
    }

    /// Step 2 of SEMANTICS §4, before sample `n`'s control: returns `true` exactly
    /// once per episode, at the first sample whose `RR_{n−1} > λ·R_bmk`.
    // Always inlined: a few operations on every sample, where a call would
    // cost as much again (instructions per update: docs/BENCHMARKS.md).
    #[inline(always)]
    pub fn check_before_control(&mut self) -> bool {
        if self.running_reward > self.active_threshold {
            self.latch();
            true
        } else {
            false
        }
    }

    // Inlined: its one caller's branch is taken once an episode, so it
    // costs no time inline, and a call of its own costs flash
    // (docs/BENCHMARKS.md).
    #[inline(always)]
    fn latch(&mut self) {
        // After 2³² samples the counter wraps (see `skip_sample`); a switch
        // exactly then is reported at the last sample number instead of 0.
        self.switched_at = Some(NonZeroU32::new(self.sample).unwrap_or(NonZeroU32::MAX));
        self.reward_at_switch = self.running_reward;
        self.active_threshold = f32::INFINITY;
    }

    /// Step 4 of SEMANTICS §4: `RR_n = RR_{n−1} + e_n²/T` (`w_n·e_n²/T` with a
    /// cost weight, feature `weighted-cost`), and the sample count
    /// moves on.
    // Always inlined: a few operations on every sample, where a call would
    // cost as much again (instructions per update: docs/BENCHMARKS.md).
    #[inline(always)]
    pub fn record_error(&mut self, error: f32) {
        let squared = error * error;
        self.rule.record(
            error,
            squared,
            self.sample,
            self.config,
            &mut self.active_threshold,
        );
        // The rule sees the error itself (a weight is no divergence); the
        // cost sees it weighed. `e²·1` is `e²` to the bit.
        #[cfg(feature = "weighted-cost")]
        let squared = squared * self.config.cost_weight(self.sample);
        self.running_reward = self
            .rule
            .accumulate(self.running_reward, squared, self.config);
        self.skip_sample();
    }

    /// [`Supervisor::record_error`] for sample `setpoint − measurement =
    /// error`: with a forgetting cost, a setpoint other than the last
    /// sample's restarts the cost first.
    // Always inlined: a few operations on every sample (docs/BENCHMARKS.md).
    #[inline(always)]
    pub fn record_sample(&mut self, setpoint: f32, error: f32) {
        if self.rule.setpoint_changed(setpoint, self.config) {
            self.running_reward = 0.0;
        }
        self.record_error(error);
    }

    /// Counts a faulted sample (a non-finite measurement or term): it adds
    /// nothing to `RR`, which has no error to add, and, when the check is
    /// armed, switches to the baseline before the next sample (SEMANTICS §5):
    /// gains on trial whose output was held or safe say nothing about the
    /// loop, and a loop that faults every sample would otherwise never be
    /// switched.
    pub fn record_fault(&mut self) {
        self.faults = self.faults.saturating_add(1);
        // Armed (finite) or tripped (−∞), never NaN: `!=` branches once,
        // `<` twice (flash: docs/BENCHMARKS.md).
        if self.active_threshold != f32::INFINITY {
            // Below any `RR`: the next check latches.
            self.active_threshold = f32::NEG_INFINITY;
        }
        self.skip_sample();
    }

    #[inline(always)]
    fn skip_sample(&mut self) {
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
        self.faults = 0;
        self.rule = S::new(self.config);
        self.arm();
    }

    fn arm(&mut self) {
        self.active_threshold = if self.enabled && self.switched_at.is_none() {
            self.rule.threshold(self.sample, self.config)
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

    /// Faulted samples of this episode (saturating).
    pub const fn faults(&self) -> u16 {
        self.faults
    }

    /// Sample of the switch, if any.
    pub const fn switched_at(&self) -> Option<u32> {
        match self.switched_at {
            Some(sample) => Some(sample.get()),
            None => None,
        }
    }

    /// Switched, or armed with `RR` past the threshold in force: the
    /// episode has failed, whether or not a check is left to see it.
    pub fn failed(&self) -> bool {
        self.switched_at.is_some() || self.running_reward > self.active_threshold
    }

    /// `RR` that triggered the switch, if any.
    pub const fn reward_at_switch(&self) -> Option<f32> {
        match self.switched_at {
            Some(_) => Some(self.reward_at_switch),
            None => None,
        }
    }

    /// The settings.
    pub const fn config(&self) -> &'a SupervisorConfig {
        self.config
    }
}
