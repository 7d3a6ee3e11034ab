//! `pidtune map`: the stability map, its figure and its optimum.

use super::{is_png, json};
use serde_json::Value;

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
    assert!(csv.starts_with("kp,ti,td,mse,peak,heuristic_unstable,exact_unstable"));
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
fn the_map_and_the_optimum_follow_the_ranges() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("narrow.toml");
    std::fs::write(
        &config,
        "[ranges]\nkp = [0.0, 2.5]\nti = [5.0, 15.0]\ntd = [0.0, 10.0]\n[baseline]\nkp = 2.0\nti = 8.85\ntd = 5.9\n",
    )
    .unwrap();
    let config = config.to_str().unwrap();
    let out = dir.path().join("map");
    let map = json(&[
        "map",
        "--config",
        config,
        "--case",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(map["points"], 41 * 41 * 41);
    assert!(map["optimum"]["kp"].as_f64().unwrap() <= 2.5);
    assert!(map["optimum"]["ti"].as_f64().unwrap() >= 5.0);
    let csv = std::fs::read_to_string(out.join("map.csv")).unwrap();
    let kps: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(kps.iter().copied().fold(0.0, f64::max), 2.5);
    let run = dir.path().join("run");
    let tune = json(&[
        "tune",
        "--config",
        config,
        "--episodes",
        "50",
        "--out",
        run.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        tune["optimum"], map["optimum"],
        "scored against the optimum of its own ranges"
    );
}
