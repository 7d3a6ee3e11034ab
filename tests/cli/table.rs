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
