//! The helpers every test module shares: run `pidtune`, read its JSON,
//! check a refusal, the example loops, and the argument lists that several
//! modules pass alike.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

pub(crate) fn pidtune(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(args)
        .output()
        .expect("pidtune runs")
}

pub(crate) fn json(args: &[&str]) -> Value {
    let out = pidtune(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

/// Runs `args`, which must be refused: exit 2, and `says` on stderr.
pub(crate) fn assert_refused(args: &[&str], says: &str) {
    let out = pidtune(args);
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(says), "{args:?}: {stderr}");
}

/// A temporary path as the argument a command takes (a test's paths are
/// UTF-8).
pub(crate) fn arg(path: &Path) -> &str {
    path.to_str().expect("a UTF-8 path")
}

/// The logger's columns and the loop around its record, for `identify` on
/// [`super::real_logs::heater_log`]: time, heater and first sensor by
/// name, a setpoint 10 °C above rest, the heater's 0–100 %.
pub(crate) const HEATER_LOG: [&str; 10] = [
    "--t",
    "Time",
    "--u",
    "Q1",
    "--y",
    "T1",
    "--setpoint",
    "10",
    "--u-limits",
    "0,100",
];

/// `identify LOG` on a heater log (`HEATER_LOG`) into `out`, then `extra`.
pub(crate) fn identify_heater<'a>(log: &'a Path, out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    [
        &["identify", arg(log)][..],
        &HEATER_LOG,
        &["--out", arg(out)],
        extra,
    ]
    .concat()
}

/// The shortest real run, for a test about its outputs rather than its
/// gains: safe-bo on the paper's loop for 3 episodes into `out`, then
/// `extra`.
pub(crate) fn short_tune<'a>(out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    [
        &[
            "tune",
            "--preset",
            "safe-bo",
            "--episodes",
            "3",
            "--out",
            arg(out),
        ][..],
        extra,
    ]
    .concat()
}

pub(crate) fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

/// The example loops of `examples/loops/`: each file holds only `[plant]`
/// and `[loop]`.
pub(crate) const EXAMPLE_LOOPS: [&str; 5] = [
    "fopdt",
    "sopdt",
    "nonminimum-phase",
    "integrating",
    "fractional-delay",
];

pub(crate) fn example(name: &str) -> String {
    format!(
        "{}/../examples/loops/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}
