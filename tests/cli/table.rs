//! `pidtune export` and `inspect`: gain tables read back.

use super::{json, pidtune};

#[test]
fn tables_of_any_size_the_format_allows_are_read() {
    // `inspect` and `export` refused valid tables of more than 256 entries.
    use pid_core::{GainTable, Gains, OutputLimits, ParamRanges, SupervisorSettings, TableEntry};
    let gains = Gains::new(4.56, 8.85, 5.9).unwrap();
    let entries: Vec<TableEntry> = (0..300u16)
        .map(|k| TableEntry {
            schedule: f32::from(k),
            gains,
        })
        .collect();
    let table = GainTable::<300>::new(
        1.0,
        OutputLimits::new(-20.0, 100.0).unwrap(),
        ParamRanges::PAPER,
        gains,
        SupervisorSettings {
            benchmark_mse: 15.0,
            lambda: 1.0,
            episode_len: 200,
        },
        &entries,
    )
    .unwrap();
    let mut bytes = vec![0; table.encoded_len()];
    table.encode(&mut bytes).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.bin");
    std::fs::write(&path, &bytes).unwrap();
    let path = path.to_str().unwrap();
    let out = pidtune(&["inspect", path]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("entry 299: schedule 299"));
    let v = json(&["export", "--table", path, "--format", "json"]);
    assert_eq!(v["entries"].as_array().unwrap().len(), 300);
    assert_eq!(v["bytes"], bytes.len());
}

#[test]
fn a_loop_with_a_setpoint_weight_and_a_filter_exports_a_version_3_table_that_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("form.toml");
    std::fs::write(
        &config,
        "[controller]\nsetpoint_weight = 0.6\nderivative_filter = 0.5\n",
    )
    .unwrap();
    let out = dir.path().join("run");
    let (config, out) = (config.to_str().unwrap(), out.to_str().unwrap());
    let run = pidtune(&[
        "tune",
        "--case",
        "2",
        "--config",
        config,
        "--episodes",
        "3",
        "--seed",
        "1",
        "--out",
        out,
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let table = format!("{out}/gains.bin");
    let v = json(&["export", "--table", &table, "--format", "json"]);
    assert_eq!(v["format_version"], 3);
    assert_eq!(v["controller"]["setpoint_weight"], 0.6);
    assert_eq!(v["controller"]["derivative_filter"], 0.5);
    let rust = pidtune(&["export", "--table", &table, "--format", "rust"]);
    let rust = String::from_utf8_lossy(&rust.stdout);
    assert!(
        rust.contains("pub const SETPOINT_WEIGHT: f32 = 0.6;"),
        "{rust}"
    );
    assert!(
        rust.contains("pub const DERIVATIVE_FILTER: f32 = 0.5;"),
        "{rust}"
    );
    assert!(rust.contains("u = Kp (b r - y) + I + D"), "{rust}");
    let c = pidtune(&["export", "--table", &table, "--format", "c"]);
    assert!(String::from_utf8_lossy(&c.stdout).contains("#define PIDTUNE_DERIVATIVE_FILTER 0.5f"));
    let inspect = pidtune(&["inspect", &table]);
    assert!(
        String::from_utf8_lossy(&inspect.stdout).contains("b = 0.6; derivative filter τf = 0.5 s")
    );
    // Checked against the plain loop, the table is for another form.
    let plain = pidtune(&["export", "--table", &table, "--format", "c", "--case", "2"]);
    assert!(!plain.status.success());
    let err = String::from_utf8_lossy(&plain.stderr);
    assert!(
        err.contains("the table's controller form is setpoint weight 0.6"),
        "{err}"
    );
    // The plain loop's table is the version it was.
    let plain_out = dir.path().join("plain");
    let plain_out = plain_out.to_str().unwrap();
    let run = pidtune(&[
        "tune",
        "--case",
        "2",
        "--episodes",
        "3",
        "--seed",
        "1",
        "--out",
        plain_out,
    ]);
    assert!(run.status.success());
    let v = json(&[
        "export",
        "--table",
        &format!("{plain_out}/gains.bin"),
        "--format",
        "json",
    ]);
    assert_eq!(v["format_version"], 1);
    assert!(v.get("controller").is_none());
}
