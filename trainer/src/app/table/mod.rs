//! Gain tables: built for a loop ([`loop_file::table`]), rendered as Rust,
//! C and JSON ([`render`]), and read back — checked by the core's own
//! reader, and against the loop they are meant for.

mod render;

pub use loop_file::table::{CAPACITY, LoopTable, Table, encode};
pub use render::{CheckedTable, rule_name, to_c, to_json, to_rust};

use crate::error::{Error, Result};
use loop_file::LoopDefinition;
use std::path::Path;

/// Output formats of `export`.
pub const FORMATS: [&str; 3] = ["rust", "c", "json"];

/// The largest table the format allows: 65 535 entries of the longest
/// version (3, with its rule and controller blocks; a cap of version 1's
/// length refused valid version 2 tables of more than 65 531 entries).
pub const MAX_TABLE_BYTES: usize = match pid_core::encoded_len(u16::MAX as usize) {
    Some(len) => len + pid_core::RULE_BLOCK_LEN + pid_core::CONTROLLER_BLOCK_LEN,
    None => usize::MAX,
};

/// Reads the table at `path`: a regular file no larger than
/// [`MAX_TABLE_BYTES`]. [`check_table`] checks it.
///
/// # Errors
/// [`Error::Io`], [`Error::Invalid`] for a file that is not a regular one or
/// too large.
pub fn read_table(path: &Path) -> Result<Vec<u8>> {
    crate::fs::read_capped(path, MAX_TABLE_BYTES as u64, "a gain table")
}

/// `bytes`, read from `path`, as the core checks them (its in-place reader,
/// as firmware reads a table).
///
/// # Errors
/// [`Error::Invalid`] naming `path` and the core's reason.
pub fn check_table<'a>(path: &Path, bytes: &'a [u8]) -> Result<CheckedTable<'a>> {
    CheckedTable::new(bytes).map_err(|e| Error::invalid(format!("{} refused: {e}", path.display())))
}

/// Checks that `table` was made for `definition`'s loop: the same sample
/// time, output limits, baseline and switch rule, and every entry's gains
/// stable on the loop's plant.
///
/// # Errors
/// [`Error::Invalid`] naming the first difference.
pub fn check_against(table: &CheckedTable<'_>, definition: &LoopDefinition) -> Result<()> {
    let table = table.view();
    let setup = &definition.setup;
    let differ = |what: &str, table: String, lp: String| {
        Err(Error::invalid(format!(
            "the table's {what} is {table}, the loop's {lp}: it was trained for another loop"
        )))
    };
    if table.sample_time() != setup.sample_time as f32 {
        return differ(
            "sample time",
            format!("{} s", table.sample_time()),
            format!("{} s", setup.sample_time),
        );
    }
    if table.limits() != setup.limits {
        let show = |l: pid_core::OutputLimits| format!("[{}, {}]", l.min(), l.max());
        return differ("output range", show(table.limits()), show(setup.limits));
    }
    if table.baseline() != setup.baseline {
        let show = |g: pid_core::Gains| format!("[{}, {}, {}]", g.kp(), g.ti(), g.td());
        return differ("baseline", show(table.baseline()), show(setup.baseline));
    }
    let show = |c: pid_core::ControllerSettings| {
        format!(
            "setpoint weight {}, derivative filter {} s",
            c.setpoint_weight, c.derivative_filter
        )
    };
    if table.controller() != setup.controller {
        return differ(
            "controller form",
            show(table.controller()),
            show(setup.controller),
        );
    }
    let rule = rule_name(table.rule().kind);
    if rule != setup.rule.name() {
        return differ(
            "supervisor rule",
            rule.to_string(),
            setup.rule.name().to_string(),
        );
    }
    // Same settings are not the same plant: a table made at another plant
    // gain (`--plant-gain`) or for another model must be stable here too.
    let closed_loop = definition.closed_loop()?;
    for (k, entry) in table.entries().enumerate() {
        let g = entry.gains;
        let rho = closed_loop.spectral_radius(g);
        if rho >= 1.0 {
            return Err(Error::invalid(format!(
                "the table's entry {} (Kp {}, τI {} s, τD {} s) is unstable on this loop's plant \
                 (spectral radius {rho:.4}): it was trained for another plant",
                k + 1,
                g.kp(),
                g.ti(),
                g.td()
            )));
        }
    }
    Ok(())
}

/// The table as `format` (one of [`FORMATS`]).
///
/// # Errors
/// An unknown format, or an encoding failure.
pub fn export(table: &CheckedTable<'_>, format: &str) -> Result<String> {
    Ok(match format {
        "rust" => to_rust(table),
        "c" => to_c(table),
        "json" => to_json(table)?,
        other => {
            return Err(Error::invalid(format!(
                "unknown format '{other}': use one of {}",
                FORMATS.join(", ")
            )));
        }
    })
}
