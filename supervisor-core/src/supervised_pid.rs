//! The firmware-facing controller: PID + supervisor, one call per sample.

use crate::{
    EpisodeRecord, LoadError, PaperOnly, RuleState, Supervisor, SupervisorConfig, SupervisorError,
};
use pid_core::{ConfigError, Gains, MeasurementFault, Pid, PidConfig};

/// A PID whose gains a [`Supervisor`] replaces by the baseline when the
/// running reward of the episode passes `λ·R_bmk`.
///
/// It borrows both configurations (shareable, `const`-constructible, in
/// flash when `static`) and holds only what changes: the active gains'
/// coefficients, the PID state and the supervisor's — 64 bytes on a 32-bit
/// MCU. The proposal of an episode is the caller's: the controller does not
/// keep a copy of it.
///
/// ```
/// use pid_core::{Gains, OutputLimits, PidConfig};
/// use supervisor_core::{SupervisedPid, SupervisorConfig};
/// let baseline = Gains::new(4.56, 8.85, 5.90)?;
/// let pid = PidConfig::new(OutputLimits::new(-20.0, 100.0)?, 1.0)?;
/// let supervisor = SupervisorConfig::new(baseline, 15.0, 1.0, 200)?;
/// let mut c = SupervisedPid::new(&pid, &supervisor)?;
/// c.start_episode(Gains::new(10.0, 1.0, 0.0)?)?;
/// // A loop that never responds: e = 7.5 each sample, RR grows by 7.5²/200.
/// while c.record().switched_at.is_none() {
///     c.update(7.5, 0.0).ok();
/// }
/// assert_eq!(c.record().switched_at, Some(54)); // RR_53 = 54·0.28125 = 15.19 > 15
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct SupervisedPid<'a, S: RuleState = PaperOnly> {
    pid: Pid<'a>,
    supervisor: Supervisor<'a, S>,
}

impl<'a> SupervisedPid<'a> {
    /// A controller on the baseline gains, at the start of an episode,
    /// running the paper's rule ([`PaperOnly`]); [`SupervisedPid::with_rule_state`]
    /// for the others.
    ///
    /// # Errors
    /// The baseline gains overflow the PID's discrete coefficients, or the
    /// configuration's rule is not the paper's.
    pub fn new(
        pid: &'a PidConfig,
        supervisor: &'a SupervisorConfig,
    ) -> Result<Self, SupervisorError> {
        Self::with_rule_state(pid, supervisor)
    }
}

impl<'a, S: RuleState> SupervisedPid<'a, S> {
    /// A controller on the baseline gains, at the start of an episode, whose
    /// supervisor keeps `S` for its rule ([`crate::AnyRule`]: every rule).
    ///
    /// ```
    /// use pid_core::{Gains, OutputLimits, PidConfig};
    /// use supervisor_core::{AnyRule, Divergence, Rule, SupervisedPid, SupervisorConfig};
    /// let baseline = Gains::new(4.56, 8.85, 5.90)?;
    /// let pid = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let rule = Rule::Divergence(Divergence::DEFAULT);
    /// let supervisor = SupervisorConfig::new(baseline, 15.0, 1.0, 200)?.with_rule(rule)?;
    /// let c: SupervisedPid<'_, AnyRule> = SupervisedPid::with_rule_state(&pid, &supervisor)?;
    /// assert!(SupervisedPid::new(&pid, &supervisor).is_err()); // paper's rule only
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// The baseline gains overflow the PID's discrete coefficients, or `S`
    /// cannot run the configuration's rule.
    pub fn with_rule_state(
        pid: &'a PidConfig,
        supervisor: &'a SupervisorConfig,
    ) -> Result<Self, SupervisorError> {
        Ok(Self {
            pid: Pid::new(pid, supervisor.baseline())?,
            supervisor: Supervisor::with_rule_state(supervisor)?,
        })
    }

    /// Starts an episode (a step test) with the agent's `explored` gains:
    /// the PID goes back to rest, `RR` and the switch latch are cleared.
    ///
    /// # Errors
    /// The gains overflow the discrete coefficients; the controller is then
    /// at rest on the baseline.
    pub fn start_episode(&mut self, explored: Gains) -> Result<(), ConfigError> {
        self.supervisor.start_episode();
        let started = self.pid.set_gains(explored);
        if started.is_err() {
            // Cannot fail: the baseline's coefficients were checked in `new`.
            self.pid.set_gains(self.baseline_gains()).ok();
        }
        // After the gains: at rest there is no output to be bumpless from,
        // so the reset also clears the rebase that a configured bumpless
        // gain change arms.
        self.pid.reset();
        started
    }

    /// Changes the explored gains in the middle of an episode, with the
    /// supervisor's state kept (the integral carries over, SEMANTICS §3). Once the
    /// loop has switched, the baseline stays in force until the next episode.
    ///
    /// # Errors
    /// The gains overflow the discrete coefficients; nothing changes.
    pub fn set_gains(&mut self, gains: Gains) -> Result<(), ConfigError> {
        if self.supervisor.switched_at().is_none() {
            self.pid.set_gains(gains)?;
        }
        Ok(())
    }

    /// One sample (SEMANTICS §4 steps 2–4): the supervisor's check, the control
    /// law with the active gains, the running reward.
    ///
    /// # Errors
    /// [`MeasurementFault`] for a non-finite setpoint or measurement: the
    /// output holds, and the sample adds nothing to `RR`.
    // Always inlined: a few operations on every sample, where a call would
    // cost as much again (instructions per update: docs/BENCHMARKS.md).
    #[inline(always)]
    pub fn update(&mut self, setpoint: f32, measurement: f32) -> Result<f32, MeasurementFault> {
        if self.supervisor.check_before_control() {
            self.switch_to_baseline();
        }
        match self.pid.update(setpoint, measurement) {
            Ok(output) => {
                self.supervisor
                    .record_sample(setpoint, setpoint - measurement);
                Ok(output)
            }
            Err(fault) => {
                self.supervisor.record_fault();
                Err(fault)
            }
        }
    }

    /// Checks a gain table in place ([`pid_core::GainTableView`]) and starts an
    /// episode with its gains at scheduling value `schedule`; returns them.
    /// A controller of the paper's rule alone ([`PaperOnly`]) reads version
    /// 1 tables only ([`RuleState::read_table`]).
    ///
    /// # Errors
    /// [`LoadError`] when the table is refused, was trained at another sample
    /// time or for another form of the law, or its gains do not fit; the controller then starts the episode
    /// on its baseline, and keeps working.
    ///
    /// ```
    /// use pid_core::{Gains, OutputLimits, PidConfig, TableError};
    /// use supervisor_core::{LoadError, SupervisedPid, SupervisorConfig};
    /// let baseline = Gains::new(4.56, 8.85, 5.90)?;
    /// let pid = PidConfig::new(OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let supervisor = SupervisorConfig::new(baseline, 15.0, 1.0, 200)?;
    /// let mut c = SupervisedPid::new(&pid, &supervisor)?;
    /// let refused = c.load_table(b"not a table", 0.3);
    /// assert!(matches!(refused, Err(LoadError::Table(TableError::TooShort { .. }))));
    /// assert!(c.pid().runs(baseline)); // the baseline keeps the loop running
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    pub fn load_table(&mut self, bytes: &[u8], schedule: f32) -> Result<Gains, LoadError> {
        let loaded = self.table_gains(bytes, schedule);
        let gains = match loaded {
            Ok(gains) => gains,
            Err(_) => self.baseline_gains(),
        };
        self.start_episode(gains).map_err(LoadError::Gains)?;
        loaded
    }

    fn table_gains(&self, bytes: &[u8], schedule: f32) -> Result<Gains, LoadError> {
        let table = S::read_table(bytes)?;
        let config = self.pid.config();
        if table.sample_time() != config.sample_time() {
            return Err(LoadError::SampleTimeMismatch);
        }
        // With the law's options only: without them a reader refuses
        // version 3, and versions 1 and 2 state no form.
        #[cfg(feature = "controller-form")]
        {
            let form = table.controller();
            if form.derivative_filter != config.derivative_filter()
                || form.setpoint_weight != config.setpoint_weight()
            {
                return Err(LoadError::ControllerMismatch);
            }
        }
        Ok(table.gains_at(schedule)?)
    }

    /// Enables or disables the supervisor's check (the paper's "without
    /// supervisor" runs).
    pub fn set_supervision(&mut self, enabled: bool) {
        self.supervisor.set_enabled(enabled);
    }

    /// The account of the episode so far.
    pub fn record(&self) -> EpisodeRecord {
        EpisodeRecord {
            switched_at: self.supervisor.switched_at(),
            reward_at_switch: self.supervisor.reward_at_switch(),
            running_reward: self.supervisor.running_reward(),
            samples: self.supervisor.sample(),
            faults: self.supervisor.faults(),
            failed: self.supervisor.failed(),
        }
    }

    /// The PID inside (integral, mode, configuration).
    pub const fn pid(&self) -> &Pid<'a> {
        &self.pid
    }

    /// Manual / automatic mode and the other PID operations.
    pub const fn pid_mut(&mut self) -> &mut Pid<'a> {
        &mut self.pid
    }

    /// The supervisor inside.
    pub const fn supervisor(&self) -> &Supervisor<'a, S> {
        &self.supervisor
    }

    /// Out of line: it runs at most once an episode, and keeping it out of
    /// [`SupervisedPid::update`] lets the caller's loop inline the update.
    #[cold]
    #[inline(never)]
    fn switch_to_baseline(&mut self) {
        // Cannot fail: the baseline's coefficients were checked in `new`.
        let baseline = self.baseline_gains();
        if self.supervisor.config().bumpless_switch() {
            self.pid.set_gains_bumpless(baseline).ok();
        } else {
            self.pid.set_gains(baseline).ok();
        }
    }

    fn baseline_gains(&self) -> Gains {
        self.supervisor.config().baseline()
    }
}
