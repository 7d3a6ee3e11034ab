//! The gain table of a loop: the one-entry table the core reads, built from
//! the resolved loop and the gains (docs/GAIN-TABLE.md) — what `tune`
//! exports and what each device episode is asked to run.

use crate::LoopDefinition;
use pid_core::{
    ControllerSettings, GainTable, Gains, OutputLimits, ParamRanges, RuleSettings,
    SupervisorSettings, TableEntry, TableError,
};

/// Entries of a table `pidtune` builds (reading takes any table the format
/// allows: [`pid_core::GainTableView`]).
pub const CAPACITY: usize = 256;

/// A table of capacity [`CAPACITY`].
pub type Table = GainTable<CAPACITY>;

/// What every one-entry table of a loop shares — its controller settings,
/// ranges, baseline, supervisor, schedule point (the plant gain) and rule —
/// so that only the gains change: the table `tune` exports, and each
/// episode a device is asked to run.
#[derive(Clone, Copy, Debug)]
pub struct LoopTable {
    sample_time: f32,
    limits: OutputLimits,
    ranges: ParamRanges,
    baseline: Gains,
    supervisor: SupervisorSettings,
    schedule: f32,
    rule: RuleSettings,
    controller: ControllerSettings,
}

impl LoopTable {
    /// The tables of `definition`'s loop under `benchmark_mse` (`R_bmk` in
    /// force) and `rule`.
    pub fn new(definition: &LoopDefinition, benchmark_mse: f32, rule: RuleSettings) -> Self {
        let setup = &definition.setup;
        Self {
            sample_time: setup.sample_time as f32,
            limits: setup.limits,
            ranges: definition.ranges,
            baseline: setup.baseline,
            supervisor: SupervisorSettings {
                benchmark_mse,
                lambda: setup.lambda,
                episode_len: setup.test.samples,
            },
            schedule: setup.model.without_integrators().static_gain() as f32,
            rule,
            controller: setup.controller,
        }
    }

    /// The baseline the tables state.
    pub const fn baseline(&self) -> Gains {
        self.baseline
    }

    /// The controller's output limits the tables state.
    pub const fn limits(&self) -> OutputLimits {
        self.limits
    }

    /// Whether the controller runs `gains` as they are at the tables'
    /// `Δt` and limits; a device runs the baseline in place of gains that
    /// overflow the discrete law.
    pub fn runs(&self, gains: Gains) -> bool {
        self.pid_config()
            .is_ok_and(|config| pid_core::Pid::new(&config, gains).is_ok())
    }

    /// The controller configuration the tables state: limits, `Δt`,
    /// setpoint weight and derivative filter.
    ///
    /// # Errors
    /// The core's checks.
    pub fn pid_config(&self) -> Result<pid_core::PidConfig, pid_core::ConfigError> {
        self.controller.pid_config(self.limits, self.sample_time)
    }

    /// The one-entry table of `gains`.
    ///
    /// # Errors
    /// The core's checks (e.g. gains outside the ranges).
    pub fn with_gains(&self, gains: Gains) -> Result<Table, TableError> {
        GainTable::new(
            self.sample_time,
            self.limits,
            self.ranges,
            self.baseline,
            self.supervisor,
            &[TableEntry {
                schedule: self.schedule,
                gains,
            }],
        )?
        .with_rule(self.rule)?
        .with_controller(self.controller)
    }
}

/// The table's bytes.
pub fn encode(table: &Table) -> Result<Vec<u8>, TableError> {
    let mut bytes = vec![0; table.encoded_len()];
    table.encode(&mut bytes)?;
    Ok(bytes)
}
