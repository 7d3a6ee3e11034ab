//! `pidtune compare`: several tuners over the same seeds.

use super::{is_png, json};

#[test]
fn compare_runs_every_preset_over_the_same_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let v = json(&[
        "compare",
        "--tuners",
        "safe-bo,default,model-free",
        "--episodes",
        "15",
        "--seeds",
        "1..2",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let tuners = v["tuners"].as_array().unwrap();
    assert_eq!(tuners.len(), 3);
    assert_eq!(tuners[0]["tuner"], "safe-bo");
    assert_eq!(tuners[1]["tuner"], "ddpg");
    assert_eq!(v["seeds"], serde_json::json!([1, 2]));
    // Fifteen episodes tune the loop for safe-bo (within 2 %) and nearly
    // for DDPG warm-started on the identified model; DDPG from scratch is
    // far from it.
    let gap = |i: usize, stat: &str| tuners[i]["gap_to_optimum_pct"][stat].as_f64().unwrap();
    assert!(gap(0, "max") <= 2.0);
    assert!(gap(1, "max") <= 3.0);
    assert!(gap(2, "median") > 10.0);
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 2 * 15);
    assert!(csv.lines().any(|l| l.starts_with("safe-bo,2,14,")));
    assert!(is_png(&out.join("tuners.png")));
    assert!(out.join("model-free/seed-2/summary.json").exists());
}
