//! `pidtune suite`: the benchmark batch.

use super::{is_png, json, pidtune};

#[test]
fn the_suite_writes_its_table_data_and_figure() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("suite");
    let v = json(&[
        "suite",
        "--only",
        "lag3,fractional-delay",
        "--episodes",
        "40",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let processes = v["processes"].as_array().unwrap();
    assert_eq!(processes.len(), 2);
    for p in processes {
        for run in ["constrained", "unconstrained"] {
            assert!(p[run]["gap_to_optimum_pct"].as_f64().is_some(), "{run}");
            assert!(
                p[run]["final"]["margins"]["max_sensitivity"]
                    .as_f64()
                    .is_some()
            );
        }
        assert_eq!(p["constrained"]["implemented_unstable_exact"], 0);
        let ms = p["constrained"]["final"]["margins"]["max_sensitivity"]
            .as_f64()
            .unwrap();
        assert!(ms <= 2.0 + 1e-3, "{ms}");
    }
    assert!(is_png(&out.join("responses.png")));
    let markdown = std::fs::read_to_string(out.join("SUITE.md")).unwrap();
    assert!(markdown.contains("| lag3 — 1/(s + 1)³ |"));
    assert!(markdown.contains("![step responses](responses.png)"));
    let unknown = pidtune(&["suite", "--only", "lag99"]);
    assert_eq!(unknown.status.code(), Some(2));
}
