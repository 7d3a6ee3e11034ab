//! `pidtune tradeoff`: the constrained optimum for a sweep of `Ms` bounds,
//! beside SIMC PI and IMC PID at the same `Ms`. Its numbers are scored
//! again by `scripts/check-tradeoff` (NumPy/SciPy, no shared code) in
//! `.ci/run`; these tests check the command's contract.

use super::{assert_refused, example, is_png, json};

#[test]
fn a_sweep_gives_each_bound_its_optimum_and_the_rules_at_the_same_ms() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tradeoff");
    let fopdt = example("fopdt");
    let v = json(&[
        "tradeoff",
        "--config",
        &fopdt,
        "--max-ms",
        "1.3,2",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(is_png(&out.join("tradeoff.png")));
    let written: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("tradeoff.json")).unwrap()).unwrap();
    assert_eq!(written["points"], v["points"]);
    assert!(
        v["choice"]
            .as_str()
            .unwrap()
            .starts_with("swept max_ms over 2 bound(s) 1.3…2")
    );
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    let ms = |g: &serde_json::Value| g["margins"]["max_sensitivity"].as_f64().unwrap();
    let mse = |g: &serde_json::Value| g["mse"].as_f64().unwrap();
    for p in points {
        let bound = p["max_ms"].as_f64().unwrap();
        let tuned = &p["tuned"];
        assert!(ms(tuned) <= bound * 1.001, "{p}");
        for rule in ["simc_pi", "imc_pid"] {
            let r = &p[rule];
            assert!((ms(r) / bound - 1.0).abs() < 0.01, "{rule}: {r}");
            assert!(r["tau_c"].as_f64().unwrap() > 0.0);
            // At equal Ms, the tuned step cost is no higher.
            assert!(mse(tuned) <= mse(r), "{rule}: {} vs {}", mse(tuned), mse(r));
        }
        for key in ["load_iae", "noise_gain", "overshoot_pct"] {
            assert!(tuned[key].as_f64().unwrap().is_finite(), "{key}");
        }
    }
    // A looser bound costs less.
    assert!(mse(&points[1]["tuned"]) < mse(&points[0]["tuned"]));
    assert!(ms(&points[1]["tuned"]) > ms(&points[0]["tuned"]));
}

#[test]
fn a_sweep_that_cannot_be_run_is_refused_in_one_line() {
    let fopdt = example("fopdt");
    assert_refused(
        &["tradeoff", "--config", &fopdt, "--max-ms", "2,1.5"],
        "--max-ms bounds must increase",
    );
    assert_refused(
        &["tradeoff", "--config", &fopdt, "--max-ms", "0.9"],
        "an Ms bound must be finite and above 1",
    );
    assert_refused(
        &["tradeoff", "--config", &fopdt, "--max-ms", "1.5,inf"],
        "an Ms bound must be finite and above 1",
    );
    // The output directory may not be an input file.
    assert_refused(
        &["tradeoff", "--config", &fopdt, "--out", &fopdt],
        "is not a directory",
    );
}

#[test]
fn a_load_weight_trades_step_cost_for_load_rejection() {
    let dir = tempfile::tempdir().unwrap();
    let fopdt = example("fopdt");
    let v = json(&[
        "tradeoff",
        "--config",
        &fopdt,
        "--max-ms",
        "2",
        "--load",
        "0,1",
        "--out",
        dir.path().to_str().unwrap(),
        "--json",
    ]);
    let points = v["points"].as_array().unwrap();
    let (alone, weighted) = (&points[0], &points[1]);
    assert_eq!(
        (
            alone["load_weight"].as_f64(),
            weighted["load_weight"].as_f64()
        ),
        (Some(0.0), Some(1.0))
    );
    let f = |p: &serde_json::Value, key: &str| p["tuned"][key].as_f64().unwrap();
    // The weight halves the load step's IAE for a few % of step cost.
    assert!(f(weighted, "load_iae") < 0.6 * f(alone, "load_iae"), "{v}");
    assert!(f(weighted, "mse") < 1.1 * f(alone, "mse"), "{v}");
    assert!(f(weighted, "mse") > f(alone, "mse"));
    // The cost it minimised is the longer episode's, not the step's.
    assert!(weighted["objective_cost"].as_f64().unwrap() != f(weighted, "mse"));
    // Beside rules at the same Ms, its load IAE is the lower.
    assert!(weighted["load_gain_over_rules_pct"].as_f64().unwrap() > 0.0);
    assert_refused(
        &["tradeoff", "--config", &fopdt, "--load", "1,0"],
        "--load weights must increase",
    );
    assert_refused(
        &["tradeoff", "--config", &fopdt, "--load", "-1"],
        "a load weight must be finite and ≥ 0",
    );
}
