//! Why a gain table was refused.

use crate::ConfigError;
use core::fmt;

/// A gain table that failed a check. The caller keeps its baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TableError {
    /// Fewer bytes than the fixed header.
    TooShort {
        /// Bytes given.
        len: usize,
    },
    /// The first four bytes are not `PIDG`.
    BadMagic,
    /// A format version this reader does not know.
    UnsupportedVersion(u16),
    /// The table declares no entry.
    NoEntries,
    /// More entries than the table's capacity `N`.
    TooManyEntries {
        /// Entries declared.
        count: usize,
        /// Capacity of the reader.
        capacity: usize,
    },
    /// The byte count disagrees with the header (truncated or padded).
    LengthMismatch {
        /// Length implied by the header.
        expected: usize,
        /// Bytes given.
        actual: usize,
    },
    /// The CRC-32 does not match the contents.
    ChecksumMismatch {
        /// CRC stored in the table.
        stored: u32,
        /// CRC of the bytes.
        computed: u32,
    },
    /// A parameter (sample time, limit, range, gain) is invalid.
    InvalidParameter(ConfigError),
    /// The number at byte `offset` is NaN or infinite.
    NonFinite {
        /// Byte offset of the value in the table.
        offset: usize,
    },
    /// A parameter range is not finite, starts below 0, or has `min > max`.
    EmptyRange,
    /// A gain set lies outside the ranges the table declares
    /// (`None`: the baseline, `Some(i)`: entry `i`).
    OutOfRange(Option<usize>),
    /// The supervisor settings are invalid (benchmark ≤ 0 or non-finite,
    /// `λ < 1`, zero episode length).
    InvalidSupervisor,
    /// The rule block (version 2) names no known rule, or a part of it is
    /// out of range.
    InvalidRule,
    /// The controller block (version 3) holds a setpoint weight outside
    /// `[0, 1]` or a negative derivative filter (feature `controller-form`,
    /// which reads version 3: without it no table gives this).
    #[cfg(feature = "controller-form")]
    InvalidController,
    /// Schedule values are not finite and strictly increasing at entry `i`.
    UnsortedSchedule(usize),
    /// Interpolation was asked at a non-finite scheduling value.
    NonFiniteSchedule,
    /// The output buffer is too small for the encoded table.
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
    },
}

impl fmt::Display for TableError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TooShort { len } => write!(f, "table is {len} bytes, shorter than its header"),
            Self::BadMagic => f.write_str("not a gain table (bad magic)"),
            Self::UnsupportedVersion(v) => write!(f, "unsupported table format version {v}"),
            Self::NoEntries => f.write_str("table has no entries"),
            Self::TooManyEntries { count, capacity } => {
                write!(f, "table has {count} entries, reader holds {capacity}")
            }
            Self::LengthMismatch { expected, actual } => {
                write!(f, "table should be {expected} bytes, got {actual}")
            }
            Self::ChecksumMismatch { stored, computed } => {
                write!(
                    f,
                    "checksum mismatch: stored {stored:#010x}, computed {computed:#010x}"
                )
            }
            Self::InvalidParameter(e) => write!(f, "invalid parameter: {e}"),
            Self::NonFinite { offset } => write!(f, "value at byte {offset} is not finite"),
            Self::EmptyRange => f.write_str("a parameter range is empty or starts below 0"),
            Self::OutOfRange(None) => f.write_str("baseline gains lie outside the declared ranges"),
            Self::OutOfRange(Some(i)) => write!(f, "entry {i} lies outside the declared ranges"),
            Self::InvalidSupervisor => f.write_str("invalid supervisor settings"),
            Self::InvalidRule => f.write_str("invalid supervisor rule"),
            #[cfg(feature = "controller-form")]
            Self::InvalidController => f.write_str(
                "invalid controller form (setpoint weight outside [0, 1] or negative filter)",
            ),
            Self::UnsortedSchedule(i) => {
                write!(
                    f,
                    "schedule is not finite and strictly increasing at entry {i}"
                )
            }
            Self::NonFiniteSchedule => f.write_str("scheduling value is not finite"),
            Self::BufferTooSmall { needed } => write!(f, "buffer too small: {needed} bytes needed"),
        }
    }
}

impl core::error::Error for TableError {}

impl From<ConfigError> for TableError {
    fn from(e: ConfigError) -> Self {
        Self::InvalidParameter(e)
    }
}
