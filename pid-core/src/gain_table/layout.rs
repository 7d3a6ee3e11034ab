//! Byte offsets of format versions 1, 2 and 3 (documented in
//! `docs/GAIN-TABLE.md`). All numbers are little-endian; f32 values are
//! IEEE 754 binary32. Version 2 is version 1 with a rule block between the
//! header and the entries; version 3 is version 2 with a controller block
//! (`b`, `τf`) between the rule block and the entries.

use super::rule::RULE_SEGMENTS;

pub(crate) const MAGIC: [u8; 4] = *b"PIDG";
/// Tables of the paper's rule.
pub(crate) const VERSION_1: u16 = 1;
/// Tables of any rule.
pub(crate) const VERSION_2: u16 = 2;
/// Tables of any rule and any controller form (setpoint weight, filter).
pub(crate) const VERSION_3: u16 = 3;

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
/// Version 2: `kind: u8, divergence_rises: u8, 0, 0`, then
/// `divergence_decay, divergence_floor` and the 16 trajectory fractions.
pub(crate) const RULE_AT: usize = HEADER_LEN;
pub(crate) const DECAY_AT: usize = RULE_AT + 4;
pub(crate) const FLOOR_AT: usize = RULE_AT + 8;
pub(crate) const TRAJECTORY_AT: usize = RULE_AT + 12;
pub(crate) const RULE_LEN: usize = 12 + 4 * RULE_SEGMENTS;
/// Version 3: `setpoint_weight, derivative_filter` (written by `encode`,
/// read with `controller-form`).
#[cfg_attr(
    not(any(feature = "controller-form", feature = "encode")),
    allow(dead_code)
)]
pub(crate) const CONTROLLER_AT: usize = RULE_AT + RULE_LEN;
pub(crate) const CONTROLLER_LEN: usize = 8;
/// `schedule, kp, ti, td`.
pub(crate) const ENTRY_LEN: usize = 16;
pub(crate) const CHECKSUM_LEN: usize = 4;

/// CRC-32/ISO-HDLC (the zlib / PNG CRC), bitwise: a table would cost 1 KiB
/// of flash to speed up a check that runs once at start-up.
pub(crate) const CHECKSUM: crc::Crc<u32, crc::NoTable> =
    crc::Crc::<u32, crc::NoTable>::new(&crc::CRC_32_ISO_HDLC);

/// Bytes before the entries in `version`.
pub(crate) const fn entries_at(version: u16) -> usize {
    match version {
        VERSION_2 => HEADER_LEN + RULE_LEN,
        // Only where version 3 is read or written: the arm costs an image
        // that does neither a few bytes.
        #[cfg(any(feature = "controller-form", feature = "encode"))]
        VERSION_3 => HEADER_LEN + RULE_LEN + CONTROLLER_LEN,
        _ => HEADER_LEN,
    }
}

/// Bytes around the entries in `version`: before them, and the checksum.
const fn frame_len(version: u16) -> usize {
    match version {
        VERSION_2 => HEADER_LEN + RULE_LEN + CHECKSUM_LEN,
        #[cfg(any(feature = "controller-form", feature = "encode"))]
        VERSION_3 => HEADER_LEN + RULE_LEN + CONTROLLER_LEN + CHECKSUM_LEN,
        _ => HEADER_LEN + CHECKSUM_LEN,
    }
}

/// Total size of a table of `version` with `count` entries, `None` on
/// overflow.
pub(crate) const fn table_len(version: u16, count: usize) -> Option<usize> {
    match count.checked_mul(ENTRY_LEN) {
        Some(entries) => match entries.checked_add(frame_len(version)) {
            Some(len) => Some(len),
            None => None,
        },
        None => None,
    }
}
