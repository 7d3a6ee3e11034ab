//! Encoding: [`GainTable`] → bytes, into a caller-provided buffer.

use super::layout::{
    BASELINE_AT, BENCHMARK_AT, CHECKSUM, CONTROLLER_AT, COUNT_AT, DECAY_AT, ENTRY_LEN,
    EPISODE_LEN_AT, FLOOR_AT, LAMBDA_AT, LENGTH_AT, MAGIC, RANGES_AT, RULE_AT, SAMPLE_TIME_AT,
    TRAJECTORY_AT, U_MAX_AT, U_MIN_AT, VERSION_1, VERSION_2, VERSION_3, VERSION_AT, entries_at,
    table_len,
};
use super::{GainTable, RuleKind, TableError};
use crate::Gains;

struct Writer<'a>(&'a mut [u8]);

impl Writer<'_> {
    fn bytes(&mut self, at: usize, value: &[u8]) {
        if let Some(slot) = at
            .checked_add(value.len())
            .and_then(|end| self.0.get_mut(at..end))
        {
            slot.copy_from_slice(value);
        }
    }

    fn f32(&mut self, at: usize, value: f32) {
        self.bytes(at, &value.to_le_bytes());
    }

    fn gains(&mut self, at: usize, gains: Gains) {
        self.f32(at, gains.kp());
        self.f32(at.saturating_add(4), gains.ti());
        self.f32(at.saturating_add(8), gains.td());
    }
}

impl<const N: usize> GainTable<N> {
    /// The format version this table encodes as, the oldest that holds it:
    /// 1 for the paper's rule and the plain law (readable by version-1
    /// readers), 2 for another rule, 3 for another controller form.
    pub fn version(&self) -> u16 {
        if !self.controller.is_plain() {
            VERSION_3
        } else if self.rule.kind == RuleKind::Paper {
            VERSION_1
        } else {
            VERSION_2
        }
    }

    /// Size of this table encoded, in bytes.
    pub fn encoded_len(&self) -> usize {
        table_len(self.version(), self.entries.len()).unwrap_or(usize::MAX)
    }

    /// Writes the table into `buffer` and returns the number of bytes
    /// written. [`GainTable::decode`] reads it back unchanged.
    ///
    /// # Errors
    /// [`TableError::BufferTooSmall`] when `buffer` is shorter than
    /// [`GainTable::encoded_len`]; [`TableError::TooManyEntries`] past the
    /// format's 65 535 entries.
    ///
    /// ```
    /// use pid_core::{GainTable, Gains, OutputLimits, ParamRanges, SupervisorSettings, TableEntry};
    /// let baseline = Gains::new(4.56, 8.85, 5.90)?;
    /// let table = GainTable::<1>::new(
    ///     1.0,
    ///     OutputLimits::new(0.0, 100.0)?,
    ///     ParamRanges::PAPER,
    ///     baseline,
    ///     SupervisorSettings { benchmark_mse: 15.0, lambda: 1.0, episode_len: 200 },
    ///     &[TableEntry { schedule: 0.3, gains: baseline }],
    /// )?;
    /// let mut buffer = [0u8; 92];
    /// let len = table.encode(&mut buffer)?;
    /// assert_eq!(GainTable::<1>::decode(&buffer[..len])?, table);
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    pub fn encode(&self, buffer: &mut [u8]) -> Result<usize, TableError> {
        let count = self.entries.len();
        let count_field = u16::try_from(count).map_err(|_| TableError::TooManyEntries {
            count,
            capacity: usize::from(u16::MAX),
        })?;
        let len = self.encoded_len();
        let len_field =
            u32::try_from(len).map_err(|_| TableError::BufferTooSmall { needed: len })?;
        let Some(out) = buffer.get_mut(..len) else {
            return Err(TableError::BufferTooSmall { needed: len });
        };
        out.fill(0);
        let mut w = Writer(out);
        w.bytes(0, &MAGIC);
        let version = self.version();
        w.bytes(VERSION_AT, &version.to_le_bytes());
        w.bytes(COUNT_AT, &count_field.to_le_bytes());
        w.bytes(LENGTH_AT, &len_field.to_le_bytes());
        w.f32(SAMPLE_TIME_AT, self.sample_time);
        w.f32(U_MIN_AT, self.limits.min());
        w.f32(U_MAX_AT, self.limits.max());
        let r = self.ranges;
        for (i, value) in [r.kp.min, r.kp.max, r.ti.min, r.ti.max, r.td.min, r.td.max]
            .into_iter()
            .enumerate()
        {
            w.f32(RANGES_AT.saturating_add(i.saturating_mul(4)), value);
        }
        w.gains(BASELINE_AT, self.baseline);
        w.f32(BENCHMARK_AT, self.supervisor.benchmark_mse);
        w.f32(LAMBDA_AT, self.supervisor.lambda);
        w.bytes(EPISODE_LEN_AT, &self.supervisor.episode_len.to_le_bytes());
        if version != VERSION_1 {
            let r = self.rule;
            w.bytes(RULE_AT, &[r.kind.code(), r.divergence_rises]);
            w.f32(DECAY_AT, r.divergence_decay);
            w.f32(FLOOR_AT, r.divergence_floor);
            for (k, f) in r.trajectory.iter().enumerate() {
                w.f32(TRAJECTORY_AT.saturating_add(k.saturating_mul(4)), *f);
            }
        }
        if version == VERSION_3 {
            w.f32(CONTROLLER_AT, self.controller.setpoint_weight);
            w.f32(
                CONTROLLER_AT.saturating_add(4),
                self.controller.derivative_filter,
            );
        }
        let mut at = entries_at(version);
        for entry in &self.entries {
            w.f32(at, entry.schedule);
            w.gains(at.saturating_add(4), entry.gains);
            at = at.saturating_add(ENTRY_LEN);
        }
        let crc = CHECKSUM.checksum(w.0.get(..at).unwrap_or_default());
        w.bytes(at, &crc.to_le_bytes());
        Ok(len)
    }
}
