//! Reading: a table checked in place in its bytes ([`GainTableView`]), every
//! check before any value is trusted; decoding copies a view into a
//! [`GainTable`].

use super::layout::{
    BASELINE_AT, BENCHMARK_AT, CHECKSUM, CHECKSUM_LEN, COUNT_AT, DECAY_AT, ENTRY_LEN,
    EPISODE_LEN_AT, FLOOR_AT, HEADER_LEN, LAMBDA_AT, LENGTH_AT, MAGIC, RANGES_AT, RULE_AT,
    RULE_LEN, SAMPLE_TIME_AT, TRAJECTORY_AT, U_MAX_AT, U_MIN_AT, VERSION_1, VERSION_2, VERSION_3,
    VERSION_AT, entries_at, table_len,
};
#[cfg(feature = "controller-form")]
use super::layout::{CONTROLLER_AT, CONTROLLER_LEN};
use super::rule::{fits_episode, follows};
use super::{
    ControllerSettings, GainTable, ParamRange, ParamRanges, RuleKind, RuleSettings,
    SupervisorSettings, TableEntry, TableError, interpolate, validate_contents,
};
use crate::{Gains, OutputLimits};

/// Little-endian bytes at `at`. The reader keeps the header and every
/// entry as fixed-size arrays, so that at the constant offsets below the
/// compiler sees the read in bounds and drops the check: the table reader is
/// the largest part of the core's flash on a Cortex-M4 (docs/BENCHMARKS.md).
/// A read out of bounds would give NaN (or 0), which every check refuses.
fn le_bytes<const L: usize>(bytes: &[u8], at: usize) -> Option<[u8; L]> {
    bytes.get(at..)?.first_chunk::<L>().copied()
}

fn f32_at(bytes: &[u8], at: usize) -> f32 {
    le_bytes(bytes, at).map_or(f32::NAN, f32::from_le_bytes)
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    le_bytes(bytes, at).map_or(0, u32::from_le_bytes)
}

fn u16_at(bytes: &[u8], at: usize) -> u16 {
    le_bytes(bytes, at).map_or(0, u16::from_le_bytes)
}

/// Gains from three checked words.
fn gains_at(bytes: &[u8], at: usize) -> Gains {
    Gains::from_checked(
        f32_at(bytes, at),
        f32_at(bytes, at.saturating_add(4)),
        f32_at(bytes, at.saturating_add(8)),
    )
}

fn range_at(bytes: &[u8], at: usize) -> ParamRange {
    ParamRange {
        min: f32_at(bytes, at),
        max: f32_at(bytes, at.saturating_add(4)),
    }
}

/// An entry of a checked table.
fn entry(bytes: &[u8; ENTRY_LEN]) -> TableEntry {
    TableEntry {
        schedule: f32_at(bytes, 0),
        gains: gains_at(bytes, 4),
    }
}

/// Offset `offset` of the table as an offset into its rule block.
const fn in_block(offset: usize) -> usize {
    offset.saturating_sub(RULE_AT)
}

/// The rule block's first two bytes: the rule's code and the detector's
/// rises.
fn code_and_rises(block: &[u8; RULE_LEN]) -> (u8, u8) {
    match le_bytes::<2>(block, 0) {
        Some([code, rises]) => (code, rises),
        None => (u8::MAX, 0),
    }
}

/// [`RuleSettings::is_valid`] on a rule block in place: no copy of the
/// settings is made to check them (flash: docs/BENCHMARKS.md).
fn rule_block_is_valid(block: &[u8; RULE_LEN], episode_len: u32) -> bool {
    let (code, rises) = code_and_rises(block);
    let settings_valid = RuleKind::from_code(code)
        .is_some_and(|kind| fits_episode(kind, episode_len))
        && RuleSettings::is_valid_divergence(
            rises,
            f32_at(block, in_block(DECAY_AT)),
            f32_at(block, in_block(FLOOR_AT)),
        );
    if !settings_valid {
        return false;
    }
    let mut previous = 0.0;
    for word in block
        .get(in_block(TRAJECTORY_AT)..)
        .unwrap_or_default()
        .chunks_exact(4)
    {
        let fraction = f32_at(word, 0);
        if !follows(previous, fraction) {
            return false;
        }
        previous = fraction;
    }
    previous == 1.0
}

/// A gain table checked in place: every check of [`GainTable::decode`]
/// (magic, version, length, CRC-32, values, ranges, sorted schedule), with
/// the entries left in the caller's bytes — in flash, for firmware — and
/// read when interpolated. No capacity to choose, nothing copied.
///
/// ```
/// use pid_core::{GainTable, GainTableView, TableError};
/// # use pid_core::{Gains, OutputLimits, ParamRanges, SupervisorSettings, TableEntry};
/// # let g = Gains::new(4.0, 8.0, 5.0)?;
/// # let table = GainTable::<2>::new(1.0, OutputLimits::new(0.0, 100.0)?, ParamRanges::PAPER, g,
/// #     SupervisorSettings { benchmark_mse: 15.0, lambda: 1.0, episode_len: 200 },
/// #     &[TableEntry { schedule: 0.0, gains: g }, TableEntry { schedule: 1.0, gains: Gains::new(6.0, 8.0, 5.0)? }])?;
/// # let mut bytes = [0u8; 128];
/// # let len = table.encode(&mut bytes)?;
/// # let bytes = &bytes[..len];
/// let view = GainTableView::new(bytes)?;
/// assert_eq!(view.gains_at(0.5)?, Gains::new(5.0, 8.0, 5.0)?);
/// let mut corrupted = bytes.to_vec();
/// corrupted[80] ^= 1;
/// assert!(matches!(GainTableView::new(&corrupted), Err(TableError::ChecksumMismatch { .. })));
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainTableView<'a> {
    // Every check passed: every read below is of a finite, valid value.
    header: &'a [u8; HEADER_LEN],
    /// Version 2's rule block; `None` in version 1 (the paper's rule).
    rule: Option<&'a [u8; RULE_LEN]>,
    /// Version 3's controller block; `None` before (the plain law). Only
    /// with feature `controller-form`, which reads version 3.
    #[cfg(feature = "controller-form")]
    controller: Option<&'a [u8; CONTROLLER_LEN]>,
    entries: &'a [[u8; ENTRY_LEN]],
    limits: OutputLimits,
}

impl<'a> GainTableView<'a> {
    /// Checks `bytes` as a table of format version 1, 2 or, with feature
    /// `controller-form`, 3.
    ///
    /// # Errors
    /// The first check that fails, as a [`TableError`].
    pub fn new(bytes: &'a [u8]) -> Result<Self, TableError> {
        Self::check::<true>(bytes)
    }

    /// Checks `bytes` as a table of format version 1, the paper's rule:
    /// the reader of a controller that runs only that rule, which cannot
    /// enforce the rule a version 2 table was trained under. It carries no
    /// code for the rule block (flash: docs/BENCHMARKS.md).
    ///
    /// ```
    /// use pid_core::{GainTableView, TableError};
    /// # use pid_core::{GainTable, Gains, OutputLimits, ParamRanges, RuleSettings, RuleKind, SupervisorSettings, TableEntry};
    /// # let g = Gains::new(4.0, 8.0, 5.0)?;
    /// # let paper = GainTable::<1>::new(1.0, OutputLimits::new(0.0, 100.0)?, ParamRanges::PAPER, g,
    /// #     SupervisorSettings { benchmark_mse: 15.0, lambda: 1.0, episode_len: 200 },
    /// #     &[TableEntry { schedule: 0.0, gains: g }])?;
    /// # let divergence = paper.clone().with_rule(RuleSettings { kind: RuleKind::Divergence, ..RuleSettings::PAPER })?;
    /// # let (mut b1, mut b2) = ([0u8; 128], [0u8; 256]);
    /// # let (n1, n2) = (paper.encode(&mut b1)?, divergence.encode(&mut b2)?);
    /// # let (v1, v2) = (&b1[..n1], &b2[..n2]);
    /// assert_eq!(GainTableView::paper(v1)?.version(), 1);
    /// assert_eq!(GainTableView::paper(v2), Err(TableError::UnsupportedVersion(2)));
    /// assert_eq!(GainTableView::new(v2)?.version(), 2);
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// The first check that fails, as a [`TableError`];
    /// [`TableError::UnsupportedVersion`] for a version 2 or 3 table.
    pub fn paper(bytes: &'a [u8]) -> Result<Self, TableError> {
        Self::check::<false>(bytes)
    }

    /// Every check, of version 1 and, when `RULES`, versions 2 and 3.
    /// Inlined into each reader, so that the paper's keeps none of their
    /// code.
    #[inline(always)]
    fn check<const RULES: bool>(bytes: &'a [u8]) -> Result<Self, TableError> {
        if bytes.len() < HEADER_LEN + CHECKSUM_LEN {
            return Err(TableError::TooShort { len: bytes.len() });
        }
        if le_bytes::<4>(bytes, 0) != Some(MAGIC) {
            return Err(TableError::BadMagic);
        }
        let version = u16_at(bytes, VERSION_AT);
        let version = match version {
            VERSION_1 => VERSION_1,
            VERSION_2 if RULES => VERSION_2,
            // The form's code only where the law has its options.
            VERSION_3 if RULES && cfg!(feature = "controller-form") => VERSION_3,
            _ => return Err(TableError::UnsupportedVersion(version)),
        };
        let count = usize::from(u16_at(bytes, COUNT_AT));
        if count == 0 {
            return Err(TableError::NoEntries);
        }
        let expected = table_len(version, count).unwrap_or(usize::MAX);
        let declared = usize::try_from(u32_at(bytes, LENGTH_AT)).unwrap_or(usize::MAX);
        if declared != expected || bytes.len() != expected {
            return Err(TableError::LengthMismatch {
                expected,
                actual: bytes.len(),
            });
        }
        let body_len = expected.saturating_sub(CHECKSUM_LEN);
        let (body, checksum) = bytes.split_at_checked(body_len).unwrap_or_default();
        let stored = u32_at(checksum, 0);
        let computed = CHECKSUM.checksum(body);
        if stored != computed {
            return Err(TableError::ChecksumMismatch { stored, computed });
        }
        let (Some(header), Some(after_header)) =
            (body.first_chunk::<HEADER_LEN>(), body.get(HEADER_LEN..))
        else {
            return Err(TableError::TooShort { len: bytes.len() });
        };
        let rule = match version {
            VERSION_2 => after_header.first_chunk::<RULE_LEN>(),
            // An arm of its own: `VERSION_2 | VERSION_3` costs the any-rule
            // image 8 bytes even where version 3 is refused above.
            #[cfg(feature = "controller-form")]
            VERSION_3 => after_header.first_chunk::<RULE_LEN>(),
            _ => None,
        };
        #[cfg(feature = "controller-form")]
        let controller = match version {
            VERSION_3 => body
                .get(CONTROLLER_AT..)
                .and_then(|b| b.first_chunk::<CONTROLLER_LEN>()),
            _ => None,
        };
        let entries_from = entries_at(version);
        let entry_bytes = body.get(entries_from..).unwrap_or_default();
        // Every number from the sample time on is an f32 but the episode
        // length and the rule's first word: one loop checks them all
        // finite, so that no later check (nor a reader of a value) has to.
        let (entries, _) = entry_bytes.as_chunks::<ENTRY_LEN>();
        let numbers = body
            .get(SAMPLE_TIME_AT..)
            .unwrap_or_default()
            .chunks_exact(4);
        for (offset, word) in (SAMPLE_TIME_AT..).step_by(4).zip(numbers) {
            let integer = offset == EPISODE_LEN_AT || (rule.is_some() && offset == RULE_AT);
            if !integer && !f32_at(word, 0).is_finite() {
                return Err(TableError::NonFinite { offset });
            }
        }
        let view = Self {
            header,
            rule,
            #[cfg(feature = "controller-form")]
            controller,
            entries,
            limits: OutputLimits::of_finite(f32_at(header, U_MIN_AT), f32_at(header, U_MAX_AT))?,
        };
        // Version 1's rule is the paper's, valid by construction.
        if let Some(block) = view.rule
            && !rule_block_is_valid(block, view.supervisor().episode_len)
        {
            return Err(TableError::InvalidRule);
        }
        validate_contents(
            view.sample_time(),
            &view.ranges(),
            view.baseline(),
            view.supervisor(),
            view.entries(),
        )?;
        // After the sample time's check: the filter's pole divides by it.
        #[cfg(feature = "controller-form")]
        if view.controller.is_some() && !view.controller().is_valid(view.sample_time()) {
            return Err(TableError::InvalidController);
        }
        Ok(view)
    }

    /// The supervisor rule of the training (the paper's for version 1).
    pub fn rule(&self) -> RuleSettings {
        let Some(block) = self.rule else {
            return RuleSettings::PAPER;
        };
        let (code, rises) = code_and_rises(block);
        // Checked in `new`: a view holds a known rule.
        let Some(kind) = RuleKind::from_code(code) else {
            return RuleSettings::PAPER;
        };
        let mut trajectory = [0.0; super::RULE_SEGMENTS];
        for (k, f) in trajectory.iter_mut().enumerate() {
            *f = f32_at(
                block,
                in_block(TRAJECTORY_AT).saturating_add(k.saturating_mul(4)),
            );
        }
        RuleSettings {
            kind,
            trajectory,
            divergence_rises: rises,
            divergence_decay: f32_at(block, in_block(DECAY_AT)),
            divergence_floor: f32_at(block, in_block(FLOOR_AT)),
        }
    }

    /// The controller's form the table was trained with (the plain law
    /// before version 3).
    pub fn controller(&self) -> ControllerSettings {
        #[cfg(feature = "controller-form")]
        if let Some(block) = self.controller {
            return ControllerSettings {
                setpoint_weight: f32_at(block, 0),
                derivative_filter: f32_at(block, 4),
            };
        }
        ControllerSettings::PLAIN
    }

    /// The controller configuration the table was trained with: its
    /// limits, sample time and [`ControllerSettings`] (feature
    /// `controller-form`).
    ///
    /// # Errors
    /// The core's checks of each.
    #[cfg(feature = "controller-form")]
    pub fn pid_config(&self) -> Result<crate::PidConfig, crate::ConfigError> {
        self.controller()
            .pid_config(self.limits, self.sample_time())
    }

    /// The table's format version: 1 for the paper's rule and the plain
    /// law, 2 for another rule, 3 for another controller form.
    pub const fn version(&self) -> u16 {
        #[cfg(feature = "controller-form")]
        if self.controller.is_some() {
            return VERSION_3;
        }
        if self.rule.is_some() {
            VERSION_2
        } else {
            VERSION_1
        }
    }

    /// The gains at `schedule`, linearly interpolated between the entries
    /// around it and clamped to the first and last entry.
    ///
    /// # Errors
    /// [`TableError::NonFiniteSchedule`].
    pub fn gains_at(&self, schedule: f32) -> Result<Gains, TableError> {
        interpolate(self.entries(), schedule)
    }

    /// The entries, sorted by schedule.
    pub fn entries(&self) -> impl Iterator<Item = TableEntry> + use<'a> {
        self.entries.iter().map(entry)
    }

    /// Number of entries.
    pub const fn len(&self) -> usize {
        self.entries.len()
    }

    /// Always `false`: a table has at least one entry.
    pub const fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Sample time `Δt` the table was trained at, in seconds.
    pub fn sample_time(&self) -> f32 {
        f32_at(self.header, SAMPLE_TIME_AT)
    }

    /// Output limits the table was trained with.
    pub const fn limits(&self) -> OutputLimits {
        self.limits
    }

    /// Parameter ranges of the training.
    pub fn ranges(&self) -> ParamRanges {
        ParamRanges {
            kp: range_at(self.header, RANGES_AT),
            ti: range_at(self.header, RANGES_AT + 8),
            td: range_at(self.header, RANGES_AT + 16),
        }
    }

    /// Baseline gains of the training's supervisor.
    pub fn baseline(&self) -> Gains {
        gains_at(self.header, BASELINE_AT)
    }

    /// Supervisor settings of the training.
    pub fn supervisor(&self) -> SupervisorSettings {
        SupervisorSettings {
            benchmark_mse: f32_at(self.header, BENCHMARK_AT),
            lambda: f32_at(self.header, LAMBDA_AT),
            episode_len: u32_at(self.header, EPISODE_LEN_AT),
        }
    }
}

impl<const N: usize> GainTable<N> {
    /// Checks `bytes` ([`GainTableView::new`]) and copies the table into a
    /// capacity of `N` entries.
    ///
    /// # Errors
    /// Any check of [`GainTableView::new`], or
    /// [`TableError::TooManyEntries`] beyond `N`.
    pub fn decode(bytes: &[u8]) -> Result<Self, TableError> {
        let view = GainTableView::new(bytes)?;
        let mut entries = heapless::Vec::new();
        for entry in view.entries() {
            entries
                .push(entry)
                .map_err(|_| TableError::TooManyEntries {
                    count: view.len(),
                    capacity: N,
                })?;
        }
        Ok(Self {
            sample_time: view.sample_time(),
            limits: view.limits(),
            ranges: view.ranges(),
            baseline: view.baseline(),
            supervisor: view.supervisor(),
            rule: view.rule(),
            controller: view.controller(),
            entries,
        })
    }
}
