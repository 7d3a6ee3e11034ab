//! Gain tables out of a training run: the binary the core reads, the same
//! bytes as Rust and C source, and JSON.

use crate::loop_file::LoopDefinition;
use pid_core::{
    GainTable, GainTableView, Gains, OutputLimits, ParamRanges, RuleKind, RuleSettings,
    SupervisorSettings, TableEntry, TableError,
};
use serde::Serialize;
use std::fmt::Write as _;

/// Entries of a table `pidtune` builds (reading takes any table the format
/// allows: [`GainTableView`]).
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
        }
    }

    /// The baseline the tables state.
    pub const fn baseline(&self) -> Gains {
        self.baseline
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
        .with_rule(self.rule)
    }
}

/// A table's bytes with the core's view of them, checked once: what the
/// renderers below need, the bytes themselves and their values.
#[derive(Clone, Copy, Debug)]
pub struct CheckedTable<'a> {
    bytes: &'a [u8],
    view: GainTableView<'a>,
}

impl<'a> CheckedTable<'a> {
    /// `bytes` as the core's in-place reader checks them.
    ///
    /// # Errors
    /// The core's reason.
    pub fn new(bytes: &'a [u8]) -> Result<Self, TableError> {
        Ok(Self {
            bytes,
            view: GainTableView::new(bytes)?,
        })
    }

    /// The encoded bytes.
    pub const fn bytes(&self) -> &'a [u8] {
        self.bytes
    }

    /// Their values.
    pub const fn view(&self) -> &GainTableView<'a> {
        &self.view
    }
}

/// The table's bytes.
pub fn encode(table: &Table) -> Result<Vec<u8>, TableError> {
    let mut bytes = vec![0; table.encoded_len()];
    table.encode(&mut bytes)?;
    Ok(bytes)
}

fn byte_rows(bytes: &[u8], indent: &str) -> String {
    let mut out = String::new();
    for chunk in bytes.chunks(12) {
        let row: Vec<String> = chunk.iter().map(|b| format!("0x{b:02x},")).collect();
        let _ = writeln!(out, "{indent}{}", row.join(" "));
    }
    out
}

/// The rule's name as configurations spell it.
pub fn rule_name(kind: RuleKind) -> &'static str {
    match kind {
        RuleKind::Paper => "paper",
        RuleKind::Trajectory => "trajectory",
        RuleKind::Divergence => "divergence",
        RuleKind::Combined => "combined",
    }
}

fn describe(table: &GainTableView<'_>) -> String {
    let mut out = format!(" supervisor rule {}:", rule_name(table.rule().kind));
    for e in table.entries() {
        let g = e.gains;
        let _ = write!(
            out,
            " [schedule {}: Kp {}, τI {} s, τD {} s]",
            e.schedule,
            g.kp(),
            g.ti(),
            g.td()
        );
    }
    out
}

/// The law the gains are for, in one comment line: firmware written from
/// the header alone must run this form (docs/SEMANTICS.md §3).
const FORM: &str = "position form: u = Kp e + I + Kp τD (y[n-1] - y[n])/Δt, I += Kp Δt/τI · e \
    (derivative on the measurement; the integral held while it would push further into a \
    limit); e = r - y, y and u in deviation from the loop's rest, u clamped to [U_MIN, U_MAX]";

/// The loop's constants the table carries, as `(name, value, unit or
/// meaning)`: what firmware needs beside the gains to run the same law.
fn constants(table: &GainTableView<'_>) -> Vec<(&'static str, f32, &'static str)> {
    let s = table.supervisor();
    let b = table.baseline();
    vec![
        (
            "SAMPLE_TIME",
            table.sample_time(),
            "The sample time Δt (s) the gains are for",
        ),
        (
            "U_MIN",
            table.limits().min(),
            "The lower output limit, in deviation from rest",
        ),
        (
            "U_MAX",
            table.limits().max(),
            "The upper output limit, in deviation from rest",
        ),
        ("BASELINE_KP", b.kp(), "The supervisor's fallback Kp"),
        ("BASELINE_TI", b.ti(), "The supervisor's fallback τI (s)"),
        ("BASELINE_TD", b.td(), "The supervisor's fallback τD (s)"),
        (
            "R_BMK",
            s.benchmark_mse,
            "The supervisor's benchmark MSE R_bmk",
        ),
        ("LAMBDA", s.lambda, "The supervisor's λ"),
    ]
}

/// Rust source: the table's bytes as a `const`, for `GainTable::decode`,
/// and the loop's constants beside them.
pub fn to_rust(checked: &CheckedTable<'_>) -> String {
    let (bytes, table) = (checked.bytes(), checked.view());
    let mut consts = String::new();
    for (name, value, what) in constants(table) {
        let _ = writeln!(consts, "/// {what}.\npub const {name}: f32 = {value:?};");
    }
    let _ = writeln!(
        consts,
        "/// The episode length the supervisor's rule counts over (samples).\npub const EPISODE_LEN: u32 = {};",
        table.supervisor().episode_len
    );
    format!(
        "// Generated by pidtune. Gain table format v{}, see docs/gain-table.md.\n\
         //{}\n\
         // The gains are for the {FORM}.\n\
         // Read with `pid_core::GainTable::<N>::decode(&GAIN_TABLE)` or\n\
         // `controller.load_table(&GAIN_TABLE, schedule)` ({}).\n\n\
         {consts}\n\
         /// The encoded gain table.\n\
         pub const GAIN_TABLE: [u8; {}] = [\n{}];\n",
        table.version(),
        describe(table),
        if table.version() == 1 {
            "any `SupervisedPid`"
        } else {
            "a `SupervisedPid<'_, AnyRule>`: a paper-only controller refuses version 2"
        },
        bytes.len(),
        byte_rows(bytes, "    ")
    )
}

/// A C header: the same bytes, for firmware that is not Rust.
pub fn to_c(checked: &CheckedTable<'_>) -> String {
    let (bytes, table) = (checked.bytes(), checked.view());
    let mut defines = String::new();
    if let Some(first) = table.entries().next() {
        let g = first.gains;
        let _ = writeln!(defines, "#define PIDTUNE_KP {:?}f", g.kp());
        let _ = writeln!(defines, "#define PIDTUNE_TI {:?}f", g.ti());
        let _ = writeln!(defines, "#define PIDTUNE_TD {:?}f", g.td());
    }
    for (name, value, what) in constants(table) {
        let _ = writeln!(defines, "#define PIDTUNE_{name} {value:?}f /* {what} */");
    }
    let _ = writeln!(
        defines,
        "#define PIDTUNE_EPISODE_LEN {}u /* samples the supervisor's rule counts over */\n\
         #define PIDTUNE_RULE \"{}\" /* the supervisor's switch rule */",
        table.supervisor().episode_len,
        rule_name(table.rule().kind)
    );
    format!(
        "/* Generated by pidtune. Gain table format v{}, see docs/gain-table.md.\n \
         *{}\n \
         * The gains are for the {FORM}.\n \
         * Little-endian; the last 4 bytes are the CRC-32 of the rest. */\n\
         #ifndef PIDTUNE_GAIN_TABLE_H\n#define PIDTUNE_GAIN_TABLE_H\n\n#include <stdint.h>\n\n\
         #define PIDTUNE_GAIN_TABLE_LEN {}\n{}\n\
         static const uint8_t PIDTUNE_GAIN_TABLE[PIDTUNE_GAIN_TABLE_LEN] = {{\n{}}};\n\n#endif\n",
        table.version(),
        describe(table),
        bytes.len(),
        defines,
        byte_rows(bytes, "    ")
    )
}

#[derive(Serialize)]
struct EntryJson {
    schedule: f32,
    kp: f32,
    ti: f32,
    td: f32,
}

#[derive(Serialize)]
struct TableJson {
    format_version: u16,
    bytes: usize,
    sample_time: f32,
    u_min: f32,
    u_max: f32,
    ranges: [[f32; 2]; 3],
    baseline: crate::json::GainsJson,
    benchmark_mse: f32,
    lambda: f32,
    episode_len: u32,
    rule: RuleJson,
    entries: Vec<EntryJson>,
}

#[derive(Serialize)]
struct RuleJson {
    kind: &'static str,
    trajectory: [f32; pid_core::RULE_SEGMENTS],
    divergence_rises: u8,
    divergence_decay: f32,
    divergence_floor: f32,
}

/// JSON with every field of the table.
///
/// # Errors
/// [`crate::Error::Json`].
pub fn to_json(checked: &CheckedTable<'_>) -> crate::Result<String> {
    let (bytes, table) = (checked.bytes(), checked.view());
    let r = table.ranges();
    let s = table.supervisor();
    let rule = table.rule();
    let value = TableJson {
        format_version: table.version(),
        bytes: bytes.len(),
        sample_time: table.sample_time(),
        u_min: table.limits().min(),
        u_max: table.limits().max(),
        ranges: [
            [r.kp.min, r.kp.max],
            [r.ti.min, r.ti.max],
            [r.td.min, r.td.max],
        ],
        baseline: table.baseline().into(),
        benchmark_mse: s.benchmark_mse,
        lambda: s.lambda,
        episode_len: s.episode_len,
        rule: RuleJson {
            kind: rule_name(rule.kind),
            trajectory: rule.trajectory,
            divergence_rises: rule.divergence_rises,
            divergence_decay: rule.divergence_decay,
            divergence_floor: rule.divergence_floor,
        },
        entries: table
            .entries()
            .map(|e| EntryJson {
                schedule: e.schedule,
                kp: e.gains.kp(),
                ti: e.gains.ti(),
                td: e.gains.td(),
            })
            .collect(),
    };
    crate::json::to_string(&value)
}
