//! Reading: a table checked in place in its bytes ([`GainTableView`]), every
//! check before any value is trusted; decoding copies a view into a
//! [`GainTable`].

use super::layout::{
    BASELINE_AT, BENCHMARK_AT, CHECKSUM, CHECKSUM_LEN, COUNT_AT, ENTRY_LEN, EPISODE_LEN_AT,
    HEADER_LEN, LAMBDA_AT, LENGTH_AT, MAGIC, RANGES_AT, SAMPLE_TIME_AT, U_MAX_AT, U_MIN_AT,
    VERSION, VERSION_AT, table_len,
};
use super::{
    EntryCheck, GainTable, ParamRange, ParamRanges, SupervisorSettings, TableEntry, TableError,
    interpolate, validate_header,
};
use crate::{Gains, OutputLimits};

// Past the length check every read is in bounds; a read that were not would
// give NaN (or 0 for integers), which every later check refuses. So a read
// needs no error path of its own — the table reader is half the core's
// flash on a Cortex-M4 (docs/BENCHMARKS.md).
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

fn gains_at(bytes: &[u8], at: usize) -> Result<Gains, TableError> {
    let [kp, ti, td] = [0, 4, 8].map(|by| f32_at(bytes, at.saturating_add(by)));
    Ok(Gains::new(kp, ti, td)?)
}

fn range_at(bytes: &[u8], at: usize) -> ParamRange {
    ParamRange {
        min: f32_at(bytes, at),
        max: f32_at(bytes, at.saturating_add(4)),
    }
}

fn entry(bytes: &[u8]) -> Result<TableEntry, TableError> {
    Ok(TableEntry {
        schedule: f32_at(bytes, 0),
        gains: gains_at(bytes, 4)?,
    })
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
    sample_time: f32,
    limits: OutputLimits,
    ranges: ParamRanges,
    baseline: Gains,
    supervisor: SupervisorSettings,
    /// The entries' bytes, `count × ENTRY_LEN`, already checked.
    entries: &'a [u8],
}

impl<'a> GainTableView<'a> {
    /// Checks `bytes` as a table of format [`crate::FORMAT_VERSION`].
    ///
    /// # Errors
    /// The first check that fails, as a [`TableError`].
    pub fn new(bytes: &'a [u8]) -> Result<Self, TableError> {
        if bytes.len() < HEADER_LEN + CHECKSUM_LEN {
            return Err(TableError::TooShort { len: bytes.len() });
        }
        if le_bytes::<4>(bytes, 0) != Some(MAGIC) {
            return Err(TableError::BadMagic);
        }
        let version = u16_at(bytes, VERSION_AT);
        if version != VERSION {
            return Err(TableError::UnsupportedVersion(version));
        }
        let count = usize::from(u16_at(bytes, COUNT_AT));
        if count == 0 {
            return Err(TableError::NoEntries);
        }
        let expected = table_len(count).unwrap_or(usize::MAX);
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

        let view = Self {
            sample_time: f32_at(bytes, SAMPLE_TIME_AT),
            limits: OutputLimits::new(f32_at(bytes, U_MIN_AT), f32_at(bytes, U_MAX_AT))?,
            ranges: ParamRanges {
                kp: range_at(bytes, RANGES_AT),
                ti: range_at(bytes, RANGES_AT + 8),
                td: range_at(bytes, RANGES_AT + 16),
            },
            baseline: gains_at(bytes, BASELINE_AT)?,
            supervisor: SupervisorSettings {
                benchmark_mse: f32_at(bytes, BENCHMARK_AT),
                lambda: f32_at(bytes, LAMBDA_AT),
                episode_len: u32_at(bytes, EPISODE_LEN_AT),
            },
            entries: body.get(HEADER_LEN..).unwrap_or_default(),
        };
        validate_header(
            view.sample_time,
            view.limits,
            &view.ranges,
            view.baseline,
            view.supervisor,
        )?;
        let mut check = EntryCheck::new(view.ranges);
        for bytes in view.entries.chunks_exact(ENTRY_LEN) {
            check.next(entry(bytes)?)?;
        }
        Ok(view)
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
        // Every entry parsed in `new`, so none is dropped here.
        self.entries
            .chunks_exact(ENTRY_LEN)
            .filter_map(|bytes| entry(bytes).ok())
    }

    /// Number of entries.
    pub const fn len(&self) -> usize {
        self.entries.len() / ENTRY_LEN
    }

    /// Always `false`: a table has at least one entry.
    pub const fn is_empty(&self) -> bool {
        self.entries.is_empty()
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
            sample_time: view.sample_time,
            limits: view.limits,
            ranges: view.ranges,
            baseline: view.baseline,
            supervisor: view.supervisor,
            entries,
        })
    }
}
