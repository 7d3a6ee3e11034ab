//! Gain tables: the trainer's output that the firmware reads (SEMANTICS §7).
//!
//! The binary layout is documented in `docs/GAIN-TABLE.md`. A table is
//! refused unless every check passes: magic, version, length, CRC-32, finite
//! values, gains within the declared ranges, and a strictly increasing
//! schedule. [`GainTableView`] checks it in place (firmware reads it from
//! flash, nothing copied); [`GainTable<N>`] holds a copy in a fixed capacity
//! with no allocation, and is what the encoder writes.

mod controller;
mod error;
mod layout;
mod read;
mod rule;
#[cfg(feature = "encode")]
mod write;

pub use controller::ControllerSettings;
pub use error::TableError;
pub use read::GainTableView;
pub use rule::{MIN_RULE_EPISODE_LEN, RULE_SEGMENTS, RuleKind, RuleSettings};

use crate::{ConfigError, Gains, OutputLimits, Param, PidConfig};

/// The four bytes every table starts with.
pub const MAGIC: [u8; 4] = layout::MAGIC;
/// The newest format version this crate reads and writes: 3, which
/// carries the controller's form ([`ControllerSettings`]: setpoint weight,
/// derivative filter) beside a supervisor rule. A table is written in the
/// oldest version that holds it — version 1 for the paper's rule and the
/// plain law, which older readers read too; 2 for another rule — and all
/// three are read.
pub const FORMAT_VERSION: u16 = layout::VERSION_3;

/// Size in bytes of an encoded table of the paper's rule (version 1) with
/// `entries` entries (`None` on overflow); a table of another rule
/// (version 2) is [`RULE_BLOCK_LEN`] bytes longer.
///
/// ```
/// assert_eq!(pid_core::encoded_len(1), Some(92));
/// ```
pub const fn encoded_len(entries: usize) -> Option<usize> {
    layout::table_len(layout::VERSION_1, entries)
}

/// Bytes a version 2 table's rule block adds.
pub const RULE_BLOCK_LEN: usize = layout::RULE_LEN;

/// Bytes a version 3 table's controller block adds to version 2.
pub const CONTROLLER_BLOCK_LEN: usize = layout::CONTROLLER_LEN;

/// A closed interval `[min, max]` of one tuning parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamRange {
    /// Lower bound.
    pub min: f32,
    /// Upper bound.
    pub max: f32,
}

impl ParamRange {
    /// Whether `value` lies in the interval.
    ///
    /// ```
    /// # use pid_core::ParamRange;
    /// assert!(ParamRange { min: 0.0, max: 10.0 }.contains(10.0));
    /// ```
    pub fn contains(&self, value: f32) -> bool {
        value >= self.min && value <= self.max
    }

    fn is_finite(&self) -> bool {
        self.min.is_finite() && self.max.is_finite()
    }
}

/// The parameter ranges a table was trained for (the agent's action space).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamRanges {
    /// Range of `Kp`.
    pub kp: ParamRange,
    /// Range of `τI` in seconds.
    pub ti: ParamRange,
    /// Range of `τD` in seconds.
    pub td: ParamRange,
}

impl ParamRanges {
    /// The paper's ranges: `Kp ∈ [0, 10]`, `τI ∈ [0, 15]`, `τD ∈ [0, 10]`.
    pub const PAPER: Self = Self {
        kp: ParamRange {
            min: 0.0,
            max: 10.0,
        },
        ti: ParamRange {
            min: 0.0,
            max: 15.0,
        },
        td: ParamRange {
            min: 0.0,
            max: 10.0,
        },
    };

    /// Whether all three gains lie within their ranges.
    ///
    /// ```
    /// # use pid_core::{Gains, ParamRanges};
    /// assert!(ParamRanges::PAPER.contains(&Gains::new(4.56, 8.85, 5.90)?));
    /// assert!(!ParamRanges::PAPER.contains(&Gains::new(11.0, 8.85, 5.90)?));
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    // Out of line: one copy serves the reader's three uses (range
    // minimums, baseline, every entry), the smallest image of the forms
    // measured (flash: docs/BENCHMARKS.md).
    #[inline(never)]
    pub fn contains(&self, gains: &Gains) -> bool {
        self.kp.contains(gains.kp()) && self.ti.contains(gains.ti()) && self.td.contains(gains.td())
    }
}

/// The longest episode a supervisor accepts, `2^24` samples: its running
/// reward is an f32 sum of `e²/T`, and beyond this length even a constant
/// error's increments round away before the sum reaches the threshold
/// (SEMANTICS §5 gives the bound below it).
pub const MAX_EPISODE_LEN: u32 = 1 << 24;

/// Supervisor settings the table was trained with (SEMANTICS §5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorSettings {
    /// Benchmark `R_bmk` on the mean-squared-error scale.
    pub benchmark_mse: f32,
    /// Scale `λ ≥ 1` of the threshold `λ·R_bmk`.
    pub lambda: f32,
    /// Episode length `T` in samples (the `1/T` of the running reward),
    /// at most [`MAX_EPISODE_LEN`].
    pub episode_len: u32,
}

impl SupervisorSettings {
    /// For finite values. The switching level `λ·R_bmk` must be finite
    /// too: the supervisor compares against it, and a checked table must
    /// build one.
    fn is_valid(&self) -> bool {
        self.benchmark_mse > 0.0
            && self.lambda >= 1.0
            && self.episode_len > 0
            && self.episode_len <= MAX_EPISODE_LEN
            // Positive, so finite exactly when not +∞: the cheapest test.
            && self.lambda * self.benchmark_mse != f32::INFINITY
    }
}

/// One row of a table: gains to use at scheduling value `schedule`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableEntry {
    /// Scheduling variable (e.g. plant gain, operating point).
    pub schedule: f32,
    /// Gains at that point.
    pub gains: Gains,
}

/// A validated gain table holding up to `N` entries, without allocation.
///
/// ```
/// use pid_core::{GainTable, Gains, OutputLimits, ParamRanges, SupervisorSettings, TableEntry};
/// let table = GainTable::<4>::new(
///     1.0,
///     OutputLimits::new(0.0, 100.0)?,
///     ParamRanges::PAPER,
///     Gains::new(4.56, 8.85, 5.90)?,
///     SupervisorSettings { benchmark_mse: 15.0, lambda: 1.0, episode_len: 200 },
///     &[
///         TableEntry { schedule: 0.3, gains: Gains::new(2.87, 12.92, 3.99)? },
///         TableEntry { schedule: 0.6, gains: Gains::new(1.44, 12.92, 3.99)? },
///     ],
/// )?;
/// let mid = table.gains_at(0.45)?;
/// assert!((mid.kp() - 2.155).abs() < 1e-5);
/// assert_eq!(table.gains_at(9.0)?, table.entries()[1].gains); // clamped at the ends
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct GainTable<const N: usize> {
    sample_time: f32,
    limits: OutputLimits,
    ranges: ParamRanges,
    baseline: Gains,
    supervisor: SupervisorSettings,
    rule: RuleSettings,
    controller: ControllerSettings,
    entries: heapless::Vec<TableEntry, N>,
}

impl<const N: usize> GainTable<N> {
    /// Builds a table from its parts, with the same checks as decoding.
    ///
    /// # Errors
    /// The [`TableError`] of the first failed check.
    pub fn new(
        sample_time: f32,
        limits: OutputLimits,
        ranges: ParamRanges,
        baseline: Gains,
        supervisor: SupervisorSettings,
        entries: &[TableEntry],
    ) -> Result<Self, TableError> {
        if entries.is_empty() {
            return Err(TableError::NoEntries);
        }
        let entries =
            heapless::Vec::from_slice(entries).map_err(|_| TableError::TooManyEntries {
                count: entries.len(),
                capacity: N,
            })?;
        let table = Self {
            sample_time,
            limits,
            ranges,
            baseline,
            supervisor,
            rule: RuleSettings::PAPER,
            controller: ControllerSettings::PLAIN,
            entries,
        };
        table.validate()?;
        Ok(table)
    }

    /// The same table with the supervisor rule it was trained under (the
    /// paper's by default).
    ///
    /// # Errors
    /// [`TableError::InvalidRule`]: a part of the rule is out of range, or
    /// the episode is shorter than a rule other than the paper's needs.
    pub fn with_rule(self, rule: RuleSettings) -> Result<Self, TableError> {
        let finite = rule.trajectory.iter().all(|f| f.is_finite())
            && rule.divergence_decay.is_finite()
            && rule.divergence_floor.is_finite();
        if !(finite && rule.is_valid(self.supervisor.episode_len)) {
            return Err(TableError::InvalidRule);
        }
        Ok(Self { rule, ..self })
    }

    /// The supervisor rule of the training.
    pub const fn rule(&self) -> RuleSettings {
        self.rule
    }

    /// The same table for a controller of another form: setpoint weight
    /// and derivative filter (the plain law by default).
    ///
    /// ```
    /// # use pid_core::{ControllerSettings, GainTable, Gains, OutputLimits, ParamRanges, SupervisorSettings, TableEntry};
    /// # let g = Gains::new(4.0, 8.0, 5.0)?;
    /// # let table = GainTable::<1>::new(1.0, OutputLimits::new(0.0, 100.0)?, ParamRanges::PAPER, g,
    /// #     SupervisorSettings { benchmark_mse: 15.0, lambda: 1.0, episode_len: 200 },
    /// #     &[TableEntry { schedule: 0.0, gains: g }])?;
    /// let form = ControllerSettings { setpoint_weight: 0.5, derivative_filter: 0.8 };
    /// let table = table.with_controller(form)?;
    /// assert_eq!(table.version(), 3);
    /// let mut bytes = [0u8; 256];
    /// let len = table.encode(&mut bytes)?;
    /// assert_eq!(GainTable::<1>::decode(&bytes[..len])?.controller(), form);
    /// assert!(table.with_controller(ControllerSettings { setpoint_weight: 2.0, ..form }).is_err());
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`TableError::InvalidController`]: `b` outside `[0, 1]`, a negative
    /// or non-finite filter.
    #[cfg(feature = "controller-form")]
    pub fn with_controller(self, controller: ControllerSettings) -> Result<Self, TableError> {
        if controller
            .pid_config(self.limits, self.sample_time)
            .is_err()
        {
            return Err(TableError::InvalidController);
        }
        Ok(Self { controller, ..self })
    }

    /// The controller's form: setpoint weight and derivative filter.
    pub const fn controller(&self) -> ControllerSettings {
        self.controller
    }

    /// The controller configuration the table was trained with: its
    /// limits, sample time and [`ControllerSettings`] (feature
    /// `controller-form`).
    ///
    /// # Errors
    /// The core's checks of each.
    #[cfg(feature = "controller-form")]
    pub fn pid_config(&self) -> Result<PidConfig, ConfigError> {
        self.controller.pid_config(self.limits, self.sample_time)
    }

    fn validate(&self) -> Result<(), TableError> {
        // What the reader checks for every number at once (finite), here
        // for the fields whose type does not guarantee it.
        PidConfig::new(self.limits, self.sample_time)?;
        let ParamRanges { kp, ti, td } = self.ranges;
        if !(kp.is_finite() && ti.is_finite() && td.is_finite()) {
            return Err(TableError::EmptyRange);
        }
        if !(self.supervisor.benchmark_mse.is_finite() && self.supervisor.lambda.is_finite()) {
            return Err(TableError::InvalidSupervisor);
        }
        if let Some(index) = self.entries.iter().position(|e| !e.schedule.is_finite()) {
            return Err(TableError::UnsortedSchedule(index));
        }
        validate_contents(
            self.sample_time,
            &self.ranges,
            self.baseline,
            self.supervisor,
            self.entries.iter().copied(),
        )?;
        Ok(())
    }

    /// Gains at scheduling value `schedule`: linear interpolation between the
    /// neighbouring entries, clamped to the first and last entry outside.
    ///
    /// # Errors
    /// [`TableError::NonFiniteSchedule`] for NaN or ±∞.
    pub fn gains_at(&self, schedule: f32) -> Result<Gains, TableError> {
        interpolate(self.entries.iter().copied(), schedule)
    }

    /// Sample time `Δt` the table was trained at, in seconds.
    pub const fn sample_time(&self) -> f32 {
        self.sample_time
    }

    /// Output limits the table was trained with.
    pub const fn limits(&self) -> OutputLimits {
        self.limits
    }

    /// Parameter ranges of the training.
    pub const fn ranges(&self) -> ParamRanges {
        self.ranges
    }

    /// Baseline gains of the training's supervisor.
    pub const fn baseline(&self) -> Gains {
        self.baseline
    }

    /// Supervisor settings of the training.
    pub const fn supervisor(&self) -> SupervisorSettings {
        self.supervisor
    }

    /// The entries, sorted by schedule.
    pub fn entries(&self) -> &[TableEntry] {
        &self.entries
    }
}

/// Every check of a table whose numbers are all finite (and whose limits
/// are valid by type), in order: sample time, range minimums non-negative,
/// supervisor, ranges non-empty, baseline, entries.
#[inline(always)]
fn validate_contents(
    sample_time: f32,
    ranges: &ParamRanges,
    baseline: Gains,
    supervisor: SupervisorSettings,
    entries: impl Iterator<Item = TableEntry>,
) -> Result<(), TableError> {
    // `PidConfig::new`'s test without its finiteness half, which the
    // callers have done: calling it here would test every number's
    // finiteness again, in the reader's flash (docs/BENCHMARKS.md).
    if sample_time <= 0.0 {
        return Err(TableError::InvalidParameter(if sample_time == 0.0 {
            ConfigError::ZeroSampleTime
        } else {
            ConfigError::Negative(Param::SampleTime)
        }));
    }
    let ParamRanges { kp, ti, td } = *ranges;
    if !(kp.min >= 0.0 && ti.min >= 0.0 && td.min >= 0.0) {
        return Err(TableError::EmptyRange);
    }
    if !supervisor.is_valid() {
        return Err(TableError::InvalidSupervisor);
    }
    // One test, `ranges.contains` (kept out of line), for three kinds of
    // gain sets: the ranges' minimums (within the ranges exactly when no
    // range is empty), the baseline, and every entry.
    let minimums = Gains::from_checked(kp.min, ti.min, td.min);
    if !ranges.contains(&minimums) {
        return Err(TableError::EmptyRange);
    }
    if !ranges.contains(&baseline) {
        return Err(TableError::OutOfRange(None));
    }
    let mut previous = f32::NEG_INFINITY;
    for (index, entry) in entries.enumerate() {
        if !ranges.contains(&entry.gains) {
            return Err(TableError::OutOfRange(Some(index)));
        }
        // False for NaN too. Finite: checked by the callers (so `+∞`,
        // which passes this, too).
        let after_previous = entry.schedule > previous;
        if !after_previous {
            return Err(TableError::UnsortedSchedule(index));
        }
        previous = entry.schedule;
    }
    Ok(())
}

/// Linear interpolation over entries sorted by schedule, clamped to the
/// first and last entry.
fn interpolate(
    entries: impl Iterator<Item = TableEntry>,
    schedule: f32,
) -> Result<Gains, TableError> {
    if !schedule.is_finite() {
        return Err(TableError::NonFiniteSchedule);
    }
    let mut below: Option<TableEntry> = None;
    for above in entries {
        if schedule <= above.schedule {
            let Some(below) = below else {
                return Ok(above.gains);
            };
            // From halves, which cannot overflow even for entries more than
            // f32::MAX apart; halving is exact above the subnormals, so
            // elsewhere this is `(schedule − s₀)/(s₁ − s₀)` to the bit.
            let t = (schedule * 0.5 - below.schedule * 0.5)
                / (above.schedule * 0.5 - below.schedule * 0.5);
            // At an entry (`t = 1` exactly), its gains exactly: `a + t·(b − a)`
            // need not give `b` there in f32.
            if t >= 1.0 {
                return Ok(above.gains);
            }
            // `a + t·(b − a)` is monotone in `t` (so in the schedule) and
            // never passes `a`, but rounding can carry it a little past `b`,
            // or to ∞ near f32::MAX: then `b − r` and `b − a` have opposite
            // signs, and `b` it is. So it stays between the two entries,
            // within the ranges they passed and finite — valid gains,
            // nothing to check again. (`(1 − t)·a + t·b` is exact at both
            // ends but not monotone; `clamp` costs the image more flash.)
            let lerp = |a: f32, b: f32| {
                let r = a + t * (b - a);
                if (b - r) * (b - a) < 0.0 { b } else { r }
            };
            let (a, b) = (below.gains, above.gains);
            return Ok(Gains::from_checked(
                lerp(a.kp(), b.kp()),
                lerp(a.ti(), b.ti()),
                lerp(a.td(), b.td()),
            ));
        }
        below = Some(above);
    }
    below.map(|last| last.gains).ok_or(TableError::NoEntries)
}
