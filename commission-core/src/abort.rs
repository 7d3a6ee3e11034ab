//! Why an experiment stopped before its end.

/// Why an experiment stopped before its end; the output is back at the
/// configured rest value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Abort {
    /// A measurement was NaN or infinite.
    NonFinite = 1,
    /// A measurement left the safety band.
    OutOfBand = 2,
    /// The oscillation did not settle within the sample budget.
    NotSettled = 3,
    /// The settled oscillation's measured periods do not fit the record's
    /// capacity.
    RecordTooShort = 4,
}

impl Abort {
    /// The reason as a byte on the wire.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The reason a byte on the wire names, if any.
    pub const fn from_code(code: u8) -> Option<Self> {
        match code {
            1 => Some(Self::NonFinite),
            2 => Some(Self::OutOfBand),
            3 => Some(Self::NotSettled),
            4 => Some(Self::RecordTooShort),
            _ => None,
        }
    }
}
