//! `pidtune commission`'s refusals before it reaches the device: each is
//! one line, exit 2, and nothing is written (the runs on a device are in
//! `tests/device_loop.rs`).

use super::{arg, assert_refused};

#[test]
fn commission_refuses_what_it_cannot_run_before_connecting() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("loop.toml");
    // Nothing listens on port 9: a refusal before the link is the only
    // way these end with exit 2 and their own line.
    let base = [
        "commission",
        "--loop",
        "tcp:127.0.0.1:9",
        "--out",
        arg(&out),
    ];
    let with = |extra: &[&'static str]| [&base[..], extra].concat();
    assert_refused(
        &with(&["--step", "0"]),
        "--step must be a finite non-zero size",
    );
    assert_refused(
        &with(&["--step", "nan"]),
        "--step must be a finite non-zero size",
    );
    assert_refused(
        &with(&["--step", "5", "--band", "5,1"]),
        "two numbers, the lower first",
    );
    assert_refused(
        &[
            "commission",
            "--loop",
            "sim",
            "--step",
            "5",
            "--out",
            arg(&out),
        ],
        "commission runs on a device",
    );
    // An output that is not pidtune's is never replaced.
    std::fs::write(&out, "mine").unwrap();
    assert_refused(&with(&["--step", "5"]), "pidtune did not write it");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "mine");
    assert!(!dir.path().join("loop.bump.csv").exists());
}
