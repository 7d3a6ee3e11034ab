//! The helpers every test module shares: run `pidtune`, read its JSON,
//! check a refusal, and the example loops.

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
