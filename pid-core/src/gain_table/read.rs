//! Decoding: bytes → [`GainTable`], every check before any value is trusted.

use super::layout::{
    BASELINE_AT, BENCHMARK_AT, CHECKSUM, CHECKSUM_LEN, COUNT_AT, ENTRY_LEN, EPISODE_LEN_AT,
    HEADER_LEN, LAMBDA_AT, LENGTH_AT, MAGIC, RANGES_AT, SAMPLE_TIME_AT, U_MAX_AT, U_MIN_AT,
    VERSION, VERSION_AT, table_len,
};
use super::{GainTable, ParamRange, ParamRanges, SupervisorSettings, TableEntry, TableError};
use crate::{Gains, OutputLimits};

/// Bounds-checked little-endian reads. A read past the end cannot happen
/// after the length check; it still yields an error, not a panic.
struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn array<const L: usize>(&self, at: usize) -> Result<[u8; L], TableError> {
        at.checked_add(L)
            .and_then(|end| self.0.get(at..end))
            .and_then(|bytes| bytes.try_into().ok())
            .ok_or(TableError::TooShort { len: self.0.len() })
    }

    fn u16(&self, at: usize) -> Result<u16, TableError> {
        self.array(at).map(u16::from_le_bytes)
    }

    fn u32(&self, at: usize) -> Result<u32, TableError> {
        self.array(at).map(u32::from_le_bytes)
    }

    fn f32(&self, at: usize) -> Result<f32, TableError> {
        self.array(at).map(f32::from_le_bytes)
    }

    fn gains(&self, at: usize) -> Result<Gains, TableError> {
        Ok(Gains::new(
            self.f32(at)?,
            self.f32(offset(at, 4)?)?,
            self.f32(offset(at, 8)?)?,
        )?)
    }

    fn range(&self, at: usize) -> Result<ParamRange, TableError> {
        Ok(ParamRange {
            min: self.f32(at)?,
            max: self.f32(offset(at, 4)?)?,
        })
    }
}

fn offset(at: usize, by: usize) -> Result<usize, TableError> {
    at.checked_add(by)
        .ok_or(TableError::TooShort { len: usize::MAX })
}

impl<const N: usize> GainTable<N> {
    /// Decodes and checks a table. Nothing is allocated; a table that fails
    /// any check is refused whole.
    ///
    /// # Errors
    /// The [`TableError`] of the first failed check, in the order: size,
    /// magic, version, entry count, length, checksum, values.
    ///
    /// ```
    /// use pid_core::{GainTable, TableError};
    /// assert_eq!(GainTable::<4>::decode(b"PIDG"), Err(TableError::TooShort { len: 4 }));
    /// ```
    pub fn decode(bytes: &[u8]) -> Result<Self, TableError> {
        let reader = Reader(bytes);
        if bytes.len() < HEADER_LEN + CHECKSUM_LEN {
            return Err(TableError::TooShort { len: bytes.len() });
        }
        if reader.array::<4>(0)? != MAGIC {
            return Err(TableError::BadMagic);
        }
        let version = reader.u16(VERSION_AT)?;
        if version != VERSION {
            return Err(TableError::UnsupportedVersion(version));
        }
        let count = usize::from(reader.u16(COUNT_AT)?);
        if count == 0 {
            return Err(TableError::NoEntries);
        }
        if count > N {
            return Err(TableError::TooManyEntries { count, capacity: N });
        }
        let expected = table_len(count).ok_or(TableError::TooManyEntries { count, capacity: N })?;
        let declared = usize::try_from(reader.u32(LENGTH_AT)?).unwrap_or(usize::MAX);
        if declared != expected || bytes.len() != expected {
            return Err(TableError::LengthMismatch {
                expected,
                actual: bytes.len(),
            });
        }
        let body_len = expected
            .checked_sub(CHECKSUM_LEN)
            .ok_or(TableError::TooShort { len: 0 })?;
        let stored = reader.u32(body_len)?;
        let computed = CHECKSUM.checksum(bytes.get(..body_len).unwrap_or_default());
        if stored != computed {
            return Err(TableError::ChecksumMismatch { stored, computed });
        }

        let limits = OutputLimits::new(reader.f32(U_MIN_AT)?, reader.f32(U_MAX_AT)?)?;
        let ranges = ParamRanges {
            kp: reader.range(RANGES_AT)?,
            ti: reader.range(offset(RANGES_AT, 8)?)?,
            td: reader.range(offset(RANGES_AT, 16)?)?,
        };
        let supervisor = SupervisorSettings {
            benchmark_mse: reader.f32(BENCHMARK_AT)?,
            lambda: reader.f32(LAMBDA_AT)?,
            episode_len: reader.u32(EPISODE_LEN_AT)?,
        };
        let mut entries = heapless::Vec::<TableEntry, N>::new();
        let mut at = HEADER_LEN;
        for _ in 0..count {
            let entry = TableEntry {
                schedule: reader.f32(at)?,
                gains: reader.gains(offset(at, 4)?)?,
            };
            entries
                .push(entry)
                .map_err(|_| TableError::TooManyEntries { count, capacity: N })?;
            at = offset(at, ENTRY_LEN)?;
        }
        let table = Self {
            sample_time: reader.f32(SAMPLE_TIME_AT)?,
            limits,
            ranges,
            baseline: reader.gains(BASELINE_AT)?,
            supervisor,
            entries,
        };
        table.validate()?;
        Ok(table)
    }
}
