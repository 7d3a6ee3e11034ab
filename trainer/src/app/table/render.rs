//! A gain table's bytes as Rust and C source (the bytes and the loop's
//! constants, named, with units), and as JSON.

use pid_core::{GainTableView, RuleKind, TableError};
use serde::Serialize;
use std::fmt::Write as _;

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

/// [`FORM`] with a setpoint weight and a derivative filter (a version 3
/// table): the plain law's line is kept, word for word, for the others.
const WEIGHTED_FORM: &str = "position form: u = Kp (b r - y) + I + D, \
    D = p D[n-1] + (1 - p) Kp τD (y[n-1] - y[n])/Δt with p = τf/(τf + Δt), I += Kp Δt/τI · e \
    (setpoint weight b = SETPOINT_WEIGHT on the proportional term only; derivative on the \
    measurement, filtered with τf = DERIVATIVE_FILTER s; the integral held while it would push \
    further into a limit); e = r - y, y and u in deviation from the loop's rest, u clamped to \
    [U_MIN, U_MAX]";

/// The law's line for `table`.
fn form(table: &GainTableView<'_>) -> &'static str {
    if table.controller().is_plain() {
        FORM
    } else {
        WEIGHTED_FORM
    }
}

/// The loop's constants the table carries, as `(name, value, unit or
/// meaning)`: what firmware needs beside the gains to run the same law.
fn constants(table: &GainTableView<'_>) -> Vec<(&'static str, f32, &'static str)> {
    let s = table.supervisor();
    let b = table.baseline();
    let mut constants = vec![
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
    ];
    let form = table.controller();
    if !form.is_plain() {
        constants.push((
            "SETPOINT_WEIGHT",
            form.setpoint_weight,
            "The proportional setpoint weight b: P = Kp (b r - y)",
        ));
        constants.push((
            "DERIVATIVE_FILTER",
            form.derivative_filter,
            "The derivative filter's time constant τf (s), 0 = none",
        ));
    }
    constants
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
        "// Generated by pidtune. Gain table format v{}, see docs/GAIN-TABLE.md.\n\
         //{}\n\
         // The gains are for the {}.\n\
         // Read with `pid_core::GainTable::<N>::decode(&GAIN_TABLE)` or\n\
         // `controller.load_table(&GAIN_TABLE, schedule)` ({}).\n\n\
         {consts}\n\
         /// The encoded gain table.\n\
         pub const GAIN_TABLE: [u8; {}] = [\n{}];\n",
        table.version(),
        describe(table),
        form(table),
        match table.version() {
            1 => "any `SupervisedPid`",
            2 => "a `SupervisedPid<'_, AnyRule>`: a paper-only controller refuses version 2",
            _ => {
                "a `SupervisedPid<'_, AnyRule>` whose `PidConfig` has `with_setpoint_weight(SETPOINT_WEIGHT)` \
                 (feature `controller-form`) and `with_derivative_filter(DERIVATIVE_FILTER)`: \
                 `GainTableView::pid_config` builds it; any other refuses version 3"
            }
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
        "/* Generated by pidtune. Gain table format v{}, see docs/GAIN-TABLE.md.\n \
         *{}\n \
         * The gains are for the {}.\n \
         * Little-endian; the last 4 bytes are the CRC-32 of the rest. */\n\
         #ifndef PIDTUNE_GAIN_TABLE_H\n#define PIDTUNE_GAIN_TABLE_H\n\n#include <stdint.h>\n\n\
         #define PIDTUNE_GAIN_TABLE_LEN {}\n{}\n\
         static const uint8_t PIDTUNE_GAIN_TABLE[PIDTUNE_GAIN_TABLE_LEN] = {{\n{}}};\n\n#endif\n",
        table.version(),
        describe(table),
        form(table),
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
    baseline: pid_core::Gains,
    benchmark_mse: f32,
    lambda: f32,
    episode_len: u32,
    rule: RuleJson,
    /// Version 3's setpoint weight and derivative filter; absent for the
    /// plain law.
    #[serde(skip_serializing_if = "Option::is_none")]
    controller: Option<pid_core::ControllerSettings>,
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
        baseline: table.baseline(),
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
        controller: Some(table.controller()).filter(|c| !c.is_plain()),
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
    crate::report::to_string(&value)
}
