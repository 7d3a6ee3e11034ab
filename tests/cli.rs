//! The `pidtune` binary end to end: arguments, JSON, files, exit codes.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn pidtune(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(args)
        .output()
        .expect("pidtune runs")
}

fn json(args: &[&str]) -> Value {
    let out = pidtune(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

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
fn rules_reproduce_the_paper_table() {
    let v = json(&["rules", "--json"]);
    let gains = |key: &str| {
        let g = &v[key];
        ["kp", "ti", "td"].map(|k| (g[k].as_f64().unwrap() * 100.0).round() / 100.0)
    };
    assert_eq!(gains("imc_pid"), [3.08, 14.47, 3.55]);
    assert_eq!(gains("imc_mac"), [2.87, 12.92, 3.99]);
    assert_eq!(gains("closed_loop_specified"), [0.83, 5.0, 5.0]);
    for key in ["imc_pid", "imc_mac", "closed_loop_specified"] {
        assert!(v[key]["mse"].as_f64().unwrap() > 4.0);
    }
}

#[test]
fn map_case_one_writes_csv_png_json_and_reproduces_the_picture() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("map");
    let v = json(&[
        "map",
        "--case",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["points"], 3825);
    let csv = std::fs::read_to_string(out.join("map.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3826);
    assert!(csv.starts_with("kp,ti,td,mse,max_y,heuristic_unstable,exact_unstable"));
    assert!(is_png(&out.join("map.png")));
    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("map.json")).unwrap()).unwrap();
    assert_eq!(file, v);
    for key in [
        "heuristic_unstable_fraction",
        "exact_unstable_fraction",
        "wall_s",
    ] {
        assert!(v[key].as_f64().is_some(), "{key}");
    }
    // Optimum inside the stable region, no worse than the grid, baseline near the edge.
    assert!(v["optimum"]["mse"].as_f64() <= v["grid_best"]["mse"].as_f64());
    assert!(
        v["optimum_spectral_radius"].as_f64().unwrap()
            < v["baseline_spectral_radius"].as_f64().unwrap()
    );
    let rho0 = v["baseline_spectral_radius"].as_f64().unwrap();
    assert!(rho0 > 0.985 && rho0 < 1.0);
}

#[test]
fn bad_arguments_are_one_line_and_exit_2() {
    for args in [
        &["simulate", "--kp", "x", "--ti", "1", "--td", "1"][..],
        &["simulate", "--kp", "-1", "--ti", "1", "--td", "1"],
        &["simulate", "--kp", "1", "--ti", "nan", "--td", "1"],
        &[
            "simulate", "--kp", "1", "--ti", "1", "--td", "1", "--u-min", "5", "--u-max", "5",
        ],
        &[
            "simulate", "--kp", "1", "--ti", "1", "--td", "1", "--r-bmk", "soon",
        ],
        &[
            "simulate",
            "--kp",
            "1",
            "--ti",
            "1",
            "--td",
            "1",
            "--lambda",
            "0.5",
            "--supervisor",
        ],
        &["simulate", "--kp", "1", "--ti", "1"],
        &["map", "--case", "3"],
        &["map", "--step", "0"],
        &["nonsense"],
    ] {
        let out = pidtune(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.trim_end().lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.starts_with("error"), "{args:?}: {stderr}");
    }
}
