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

#[test]
fn the_suite_tunes_for_a_load_weight_and_names_a_process_whose_weight_cannot_be_met() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("suite");
    let v = json(&[
        "suite",
        "--only",
        "lag3",
        "--episodes",
        "20",
        "--load",
        "0.5",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["load_weight"], 0.5);
    let p = &v["processes"][0];
    assert!(p["constrained"]["final"]["load_iae"].as_f64().unwrap() > 0.0);
    // Each episode holds the load step: twice the step's samples.
    assert_eq!(p["samples"].as_u64().unwrap() % 2, 0);
    let markdown = std::fs::read_to_string(out.join("SUITE.md")).unwrap();
    assert!(markdown.contains("--load 0.5`"), "{markdown}");
    assert!(markdown.contains("`[objective] load = 0.5`"));
    // fopdt-lag cannot cancel the load step weight 1 asks for: refused,
    // naming the process and the largest weight that fits.
    let refused = pidtune(&[
        "suite",
        "--only",
        "fopdt-lag",
        "--load",
        "1",
        "--out",
        dir.path().join("lag").to_str().unwrap(),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains("process fopdt-lag: key 'objective.load'"),
        "{err}"
    );
    assert!(err.contains("below 0.784"), "{err}");
}
