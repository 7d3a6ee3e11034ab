//! `pidtune simulate`: one step test, its metrics, the supervisor, the noise.

use super::{example, is_png, json, pidtune};

#[test]
fn simulate_runs_the_paper_baseline_with_no_other_flag() {
    let v = json(&[
        "simulate", "--kp", "4.56", "--ti", "8.85", "--td", "5.90", "--json",
    ]);
    for key in [
        "mse",
        "ise",
        "iae",
        "overshoot_pct",
        "settling_time",
        "rise_time",
        "switched_at",
        "explored",
        "implemented",
        "y",
        "u",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["y"].as_array().unwrap().len(), 200);
    assert_eq!(v["explored"]["kp"].as_f64().unwrap() as f32, 4.56);
    assert!(v["switched_at"].is_null());
    let mse = v["mse"].as_f64().unwrap();
    assert!((mse * 200.0 - v["ise"].as_f64().unwrap()).abs() < 1e-2);
    assert!(v["spectral_radius"].as_f64().unwrap() < 1.0);
}

/// The device's f32 running reward drifts over a long episode with a
/// persistent error (setpoint out of reach); the host's f64 figure does not,
/// and the summary says how far apart they are.
#[test]
fn simulate_reports_the_exact_mse_beside_the_devices_running_reward() {
    let long = ["simulate", "--samples", "100000", "--setpoint", "1000"];
    let v = json(&[&long[..], &["--json"]].concat());
    let (device, exact) = (v["mse"].as_f64().unwrap(), v["mse_exact"].as_f64().unwrap());
    assert!((exact * 1e5 - v["ise"].as_f64().unwrap()).abs() < 1e-3 * exact);
    let drift = (device - exact) / exact;
    // Worse than the paper episode's rounding, within SEMANTICS §5's bound.
    assert!(
        drift.abs() > 1e-4 && drift.abs() < 1e5 * 2f64.powi(-24),
        "{drift}"
    );
    let text = String::from_utf8_lossy(&pidtune(&long).stdout).into_owned();
    assert!(text.contains("off the exact MSE"), "{text}");
    let paper = String::from_utf8_lossy(&pidtune(&["simulate"]).stdout).into_owned();
    assert!(!paper.contains("off the exact MSE"), "{paper}");
}

#[test]
fn simulate_with_the_supervisor_switches_an_unstable_proposal() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("response.png");
    let v = json(&[
        "simulate",
        "--kp",
        "9",
        "--ti",
        "3",
        "--td",
        "1",
        "--u-min",
        "-20",
        "--supervisor",
        "--r-bmk",
        "15",
        "--lambda",
        "1",
        "--json",
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(v["switched_at"].as_u64().is_some());
    assert_eq!(v["implemented"]["kp"].as_f64().unwrap() as f32, 4.56);
    assert_eq!(v["explored"]["kp"].as_f64().unwrap() as f32, 9.0);
    assert!(is_png(&png));
}

#[test]
fn measurement_noise_is_seeded_and_evaluations_stay_noise_free() {
    let dir = tempfile::tempdir().unwrap();
    let noisy = dir.path().join("noisy.toml");
    let text = std::fs::read_to_string(example("fopdt")).unwrap();
    std::fs::write(&noisy, format!("{text}noise_std = 1.0\n")).unwrap();
    let noisy = noisy.to_str().unwrap();
    let clean = json(&["simulate", "--config", &example("fopdt"), "--json"]);
    let a = json(&["simulate", "--config", noisy, "--json"]);
    let b = json(&["simulate", "--config", noisy, "--json"]);
    assert_eq!(a["y"], b["y"], "seeded");
    assert_ne!(a["y"], clean["y"]);
    // R_bmk and the baseline's cost are the noise-free loop's.
    assert_eq!(a["r_bmk"], clean["r_bmk"]);
    let run = |seed: &str, name: &str| {
        let out = dir.path().join(name);
        let v = json(&[
            "tune",
            "--config",
            noisy,
            "--seed",
            seed,
            "--out",
            out.to_str().unwrap(),
            "--json",
        ]);
        (v, std::fs::read(out.join("episodes.csv")).unwrap())
    };
    let (first, csv1) = run("1", "one");
    let (_, csv2) = run("1", "again");
    let (_, csv3) = run("2", "other");
    assert_eq!(csv1, csv2);
    assert_ne!(csv1, csv3);
    // σ = 2 % of the setpoint: the tuned gains are still within 2 % of the
    // noise-free optimum.
    assert!(
        first["gap_to_optimum_pct"].as_f64().unwrap() <= 2.0,
        "{}",
        first["gap_to_optimum_pct"]
    );
}
