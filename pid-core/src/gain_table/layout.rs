//! Byte offsets of format version 1 (documented in `docs/gain-table.md`).
//! All numbers are little-endian; f32 values are IEEE 754 binary32.

pub(crate) const MAGIC: [u8; 4] = *b"PIDG";
pub(crate) const VERSION: u16 = 1;

pub(crate) const VERSION_AT: usize = 4;
pub(crate) const COUNT_AT: usize = 6;
pub(crate) const LENGTH_AT: usize = 8;
pub(crate) const SAMPLE_TIME_AT: usize = 12;
pub(crate) const U_MIN_AT: usize = 16;
pub(crate) const U_MAX_AT: usize = 20;
/// `kp_min, kp_max, ti_min, ti_max, td_min, td_max`.
pub(crate) const RANGES_AT: usize = 24;
/// `kp, ti, td` of the baseline.
pub(crate) const BASELINE_AT: usize = 48;
pub(crate) const BENCHMARK_AT: usize = 60;
pub(crate) const LAMBDA_AT: usize = 64;
pub(crate) const EPISODE_LEN_AT: usize = 68;
pub(crate) const HEADER_LEN: usize = 72;
/// `schedule, kp, ti, td`.
pub(crate) const ENTRY_LEN: usize = 16;
pub(crate) const CHECKSUM_LEN: usize = 4;

/// CRC-32/ISO-HDLC (the zlib / PNG CRC), bitwise: a table would cost 1 KiB
/// of flash to speed up a check that runs once at start-up.
pub(crate) const CHECKSUM: crc::Crc<u32, crc::NoTable> =
    crc::Crc::<u32, crc::NoTable>::new(&crc::CRC_32_ISO_HDLC);

/// Total size of a table with `count` entries, `None` on overflow.
pub(crate) const fn table_len(count: usize) -> Option<usize> {
    match count.checked_mul(ENTRY_LEN) {
        Some(entries) => match entries.checked_add(HEADER_LEN + CHECKSUM_LEN) {
            Some(len) => Some(len),
            None => None,
        },
        None => None,
    }
}
