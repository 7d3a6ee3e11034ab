//! The firmware-facing controller: PID + supervisor, one call per sample.

use crate::{EpisodeRecord, LoadError, Supervisor, SupervisorConfig, SupervisorError};
use pid_core::{ConfigError, GainTable, Gains, MeasurementFault, Pid, PidConfig};

/// A PID whose gains a [`Supervisor`] replaces by the baseline when the
/// running reward of the episode passes `λ·R_bmk`.
///
/// ```
/// use pid_core::{Gains, OutputLimits, PidConfig};
/// use supervisor_core::{SupervisedPid, SupervisorConfig};
/// let baseline = Gains::new(4.56, 8.85, 5.90)?;
/// let pid = PidConfig::new(baseline, OutputLimits::new(-20.0, 100.0)?, 1.0)?;
/// let mut c = SupervisedPid::new(pid, SupervisorConfig::new(baseline, 15.0, 1.0, 200)?)?;
/// c.start_episode(Gains::new(10.0, 1.0, 0.0)?)?;
/// // A loop that never responds: e = 7.5 each sample, RR grows by 7.5²/200.
/// while c.record().switched_at.is_none() {
///     c.update(7.5, 0.0).ok();
/// }
/// assert_eq!(c.record().switched_at, Some(54)); // RR_53 = 54·0.28125 = 15.19 > 15
/// assert_eq!(c.record().implemented, baseline);
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct SupervisedPid {
    pid: Pid,
    supervisor: Supervisor,
    explored: Gains,
    faults: u32,
}

impl SupervisedPid {
    /// A controller on the baseline gains, at the start of an episode.
    /// `pid`'s own gains are replaced by the supervisor's baseline.
    ///
    /// # Errors
    /// The baseline gains overflow the PID's discrete coefficients.
    pub fn new(pid: PidConfig, supervisor: SupervisorConfig) -> Result<Self, SupervisorError> {
        let baseline = supervisor.baseline();
        Ok(Self {
            pid: Pid::new(pid.with_gains(baseline))?,
            supervisor: Supervisor::new(supervisor),
            explored: baseline,
            faults: 0,
        })
    }

    /// Starts an episode (a step test) with the agent's `explored` gains:
    /// the PID goes back to rest, `RR` and the switch latch are cleared.
    ///
    /// # Errors
    /// The gains overflow the discrete coefficients; the controller is then
    /// at rest on the baseline.
    pub fn start_episode(&mut self, explored: Gains) -> Result<(), ConfigError> {
        self.pid.reset();
        self.supervisor.start_episode();
        self.faults = 0;
        match self.pid.set_gains(explored) {
            Ok(()) => {
                self.explored = explored;
                Ok(())
            }
            Err(e) => {
                // The baseline was accepted by `new`, so this cannot fail.
                self.explored = self.baseline_gains();
                self.pid.set_gains(self.explored)?;
                Err(e)
            }
        }
    }

    /// Changes the explored gains in the middle of an episode, with the
    /// supervisor's state kept (the integral carries over, SPEC §3). Once the
    /// loop has switched, the baseline stays in force until the next episode.
    ///
    /// # Errors
    /// The gains overflow the discrete coefficients; nothing changes.
    pub fn set_gains(&mut self, gains: Gains) -> Result<(), ConfigError> {
        if self.supervisor.switched_at().is_none() {
            self.pid.set_gains(gains)?;
        }
        self.explored = gains;
        Ok(())
    }

    /// One sample (SPEC §4 steps 2–4): the supervisor's check, the control
    /// law with the active gains, the running reward.
    ///
    /// # Errors
    /// [`MeasurementFault`] for a non-finite setpoint or measurement: the
    /// output holds, and the sample adds nothing to `RR`.
    // Always inlined: one call site per loop, and the caller's loop keeps
    // the state in registers (measured: docs/BENCHMARKS.md, stability map).
    #[inline(always)]
    pub fn update(&mut self, setpoint: f32, measurement: f32) -> Result<f32, MeasurementFault> {
        if self.supervisor.check_before_control() {
            self.switch_to_baseline();
        }
        match self.pid.update(setpoint, measurement) {
            Ok(output) => {
                self.supervisor.record_error(setpoint - measurement);
                Ok(output)
            }
            Err(fault) => {
                self.supervisor.skip_sample();
                self.faults = self.faults.saturating_add(1);
                Err(fault)
            }
        }
    }

    /// Decodes a gain table, and starts an episode with its gains at
    /// scheduling value `schedule`.
    ///
    /// # Errors
    /// [`LoadError`] when the table is refused, was trained at another sample
    /// time, or its gains do not fit; the controller then starts the episode
    /// on its baseline, and keeps working.
    ///
    /// ```
    /// use pid_core::{Gains, OutputLimits, PidConfig, TableError};
    /// use supervisor_core::{LoadError, SupervisedPid, SupervisorConfig};
    /// let baseline = Gains::new(4.56, 8.85, 5.90)?;
    /// let pid = PidConfig::new(baseline, OutputLimits::new(0.0, 100.0)?, 1.0)?;
    /// let mut c = SupervisedPid::new(pid, SupervisorConfig::new(baseline, 15.0, 1.0, 200)?)?;
    /// let refused = c.load_table::<4>(b"not a table", 0.3);
    /// assert!(matches!(refused, Err(LoadError::Table(TableError::TooShort { .. }))));
    /// assert_eq!(c.record().implemented, baseline);
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    pub fn load_table<const N: usize>(
        &mut self,
        bytes: &[u8],
        schedule: f32,
    ) -> Result<Gains, LoadError> {
        match self.table_gains::<N>(bytes, schedule) {
            Ok(gains) => match self.start_episode(gains) {
                Ok(()) => Ok(gains),
                Err(e) => Err(LoadError::Gains(e)),
            },
            Err(e) => {
                self.start_episode(self.baseline_gains())
                    .map_err(LoadError::Gains)?;
                Err(e)
            }
        }
    }

    fn table_gains<const N: usize>(&self, bytes: &[u8], schedule: f32) -> Result<Gains, LoadError> {
        let table = GainTable::<N>::decode(bytes)?;
        if table.sample_time() != self.pid.config().sample_time() {
            return Err(LoadError::SampleTimeMismatch);
        }
        Ok(table.gains_at(schedule)?)
    }

    /// Enables or disables the supervisor's check (the paper's "without
    /// supervisor" runs).
    pub fn set_supervision(&mut self, enabled: bool) {
        self.supervisor.set_enabled(enabled);
    }

    /// Replaces `R_bmk`, e.g. by the MSE of a baseline episode (SPEC §5
    /// `auto`: run [`SupervisedPid::start_episode`] with the baseline and
    /// supervision off for `T` samples, then pass
    /// `record().running_reward`).
    ///
    /// # Errors
    /// [`SupervisorError::InvalidBenchmark`]; the old benchmark stays.
    pub fn set_benchmark(&mut self, benchmark_mse: f32) -> Result<(), SupervisorError> {
        self.supervisor.set_benchmark(benchmark_mse)
    }

    /// The account of the episode so far.
    pub fn record(&self) -> EpisodeRecord {
        EpisodeRecord {
            explored: self.explored,
            implemented: self.pid.gains(),
            switched_at: self.supervisor.switched_at(),
            reward_at_switch: self.supervisor.reward_at_switch(),
            running_reward: self.supervisor.running_reward(),
            samples: self.supervisor.sample(),
            faults: self.faults,
        }
    }

    /// The PID inside (integral, mode, configuration).
    pub const fn pid(&self) -> &Pid {
        &self.pid
    }

    /// Manual / automatic mode and the other PID operations.
    pub fn pid_mut(&mut self) -> &mut Pid {
        &mut self.pid
    }

    /// The supervisor inside.
    pub const fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }

    /// Out of line: it runs at most once an episode, and keeping it out of
    /// [`SupervisedPid::update`] lets the caller's loop inline the update.
    #[cold]
    #[inline(never)]
    fn switch_to_baseline(&mut self) {
        // Cannot fail: the baseline's coefficients were checked in `new`.
        self.pid.set_gains(self.baseline_gains()).ok();
    }

    fn baseline_gains(&self) -> Gains {
        self.supervisor.config().baseline()
    }
}
