//! `pidtune export` and `pidtune inspect`: gain tables as source, JSON, or
//! a report of why they are refused.

use super::LoopArgs;
use crate::app::table::{FORMATS, check_against, check_table, export as render, read_table};
use crate::error::Result;
use sim::Case;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub(super) struct ExportArgs {
    /// The gain table (gains.bin).
    #[arg(long)]
    table: PathBuf,
    /// rust, c or json.
    #[arg(long, value_parser = FORMATS)]
    format: String,
    /// With --config (or --case): check that the table was made for this loop first.
    #[command(flatten)]
    lp: LoopArgs,
}

#[derive(clap::Args, Debug)]
pub(super) struct InspectArgs {
    /// The gain table (gains.bin).
    table: PathBuf,
}

pub(super) fn export(args: &ExportArgs) -> Result<()> {
    let bytes = read_table(&args.table)?;
    let table = check_table(&args.table, &bytes)?;
    let lp = &args.lp;
    if lp.config.is_some() || lp.case.is_some() || lp.plant_gain.is_some() || lp.rule.is_some() {
        let config = args.lp.config("default", Case::Two)?;
        check_against(&table, &args.lp.resolve(&config)?)?;
    }
    let text = render(&table, &args.format)?;
    // Exactly one final newline, whether the text ends with one or not.
    out!("{}", text.strip_suffix('\n').unwrap_or(&text));
    Ok(())
}

pub(super) fn inspect(args: &InspectArgs) -> Result<()> {
    let bytes = read_table(&args.table)?;
    let t = *check_table(&args.table, &bytes)?.view();
    let r = t.ranges();
    let s = t.supervisor();
    out!(
        "{}: gain table v{}, {} bytes, checksum valid",
        args.table.display(),
        // The table's own version: a version 1 table is read as such.
        t.version(),
        bytes.len()
    );
    out!(
        "sample time {} s, output limits [{}, {}]",
        t.sample_time(),
        t.limits().min(),
        t.limits().max()
    );
    out!(
        "ranges Kp [{}, {}], τI [{}, {}] s, τD [{}, {}] s",
        r.kp.min,
        r.kp.max,
        r.ti.min,
        r.ti.max,
        r.td.min,
        r.td.max
    );
    let b = t.baseline();
    out!(
        "baseline Kp {} τI {} τD {}; supervisor R_bmk {}, λ {}, T {}",
        b.kp(),
        b.ti(),
        b.td(),
        s.benchmark_mse,
        s.lambda,
        s.episode_len
    );
    let form = t.controller();
    if !form.is_plain() {
        out!(
            "controller P = Kp·(b·r − y) with b = {}; derivative filter τf = {} s",
            form.setpoint_weight,
            form.derivative_filter
        );
    }
    let rule = t.rule();
    let name = crate::app::table::rule_name(rule.kind);
    match rule.kind {
        pid_core::RuleKind::Paper => out!("rule paper (RR > λ·R_bmk)"),
        _ => out!(
            "rule {name}: trajectory budget fractions {:?}; divergence after {} held half-cycles (decay {}, floor {})",
            rule.trajectory,
            rule.divergence_rises,
            rule.divergence_decay,
            rule.divergence_floor
        ),
    }
    for (i, e) in t.entries().enumerate() {
        out!(
            "entry {i}: schedule {} → Kp {} τI {} τD {}",
            e.schedule,
            e.gains.kp(),
            e.gains.ti(),
            e.gains.td()
        );
    }
    Ok(())
}
