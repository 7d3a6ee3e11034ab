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
fn the_suite_tunes_for_a_load_weight() {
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
    // fopdt-lag takes weight 1 with its load step at 10 % of the range
    // (when the weight sized the step it asked for more than the actuator
    // had, and was refused): its load part's squared errors are weighed.
    let lag = json(&[
        "suite",
        "--only",
        "fopdt-lag",
        "--episodes",
        "5",
        "--load",
        "1",
        "--out",
        dir.path().join("lag").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(lag["load_weight"], 1.0);
    assert!(
        lag["processes"][0]["constrained"]["final"]["load_iae"]
            .as_f64()
            .unwrap()
            > 0.0
    );
}
