//! `pidtune export` and `pidtune inspect`: gain tables as source, JSON, or
//! a report of why they are refused.

use crate::table::{self, Table};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// The gain table (gains.bin).
    #[arg(long)]
    table: PathBuf,
    /// rust, c or json.
    #[arg(long, value_parser = ["rust", "c", "json"])]
    format: String,
}

#[derive(clap::Args, Debug)]
pub struct InspectArgs {
    /// The gain table (gains.bin).
    table: PathBuf,
}

fn read(path: &Path) -> Result<Table, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Table::decode(&bytes).map_err(|e| format!("{} refused: {e}", path.display()))
}

pub fn export(args: &ExportArgs) -> Result<(), String> {
    let table = read(&args.table)?;
    let text = match args.format.as_str() {
        "rust" => table::to_rust(&table).map_err(|e| e.to_string())?,
        "c" => table::to_c(&table).map_err(|e| e.to_string())?,
        _ => table::to_json(&table)?,
    };
    print!("{text}");
    if !text.ends_with('\n') {
        println!();
    }
    Ok(())
}

pub fn inspect(args: &InspectArgs) -> Result<(), String> {
    let t = read(&args.table)?;
    let r = t.ranges();
    let s = t.supervisor();
    println!(
        "{}: gain table v{}, {} bytes, checksum valid",
        args.table.display(),
        pid_core::FORMAT_VERSION,
        t.encoded_len()
    );
    println!(
        "sample time {} s, output limits [{}, {}]",
        t.sample_time(),
        t.limits().min(),
        t.limits().max()
    );
    println!(
        "ranges Kp [{}, {}], τI [{}, {}] s, τD [{}, {}] s",
        r.kp.min, r.kp.max, r.ti.min, r.ti.max, r.td.min, r.td.max
    );
    let b = t.baseline();
    println!(
        "baseline Kp {} τI {} τD {}; supervisor R_bmk {}, λ {}, T {}",
        b.kp(),
        b.ti(),
        b.td(),
        s.benchmark_mse,
        s.lambda,
        s.episode_len
    );
    for (i, e) in t.entries().iter().enumerate() {
        println!(
            "entry {i}: schedule {} → Kp {} τI {} τD {}",
            e.schedule,
            e.gains.kp(),
            e.gains.ti(),
            e.gains.td()
        );
    }
    Ok(())
}
