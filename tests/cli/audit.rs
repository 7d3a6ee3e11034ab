//! Every gain set that ran is on record: `episodes.csv` names the gains
//! each episode ran from its first sample and for how many samples, the
//! projection of a refused proposal included, also after `--resume`; and
//! `summary.json` says which figures were measured and which predicted.

use super::{json, pidtune};
use std::path::Path;

/// The paper's loop under `Ms ≤ 1.6` with a benchmark below the baseline's
/// cost: most proposals are refused, and their projections switched.
const STRICT_LOOP: &str =
    "preset = \"model-free\"\n\n[tuning]\nmax_ms = 1.6\n\n[supervisor]\nr_bmk = 5.0\n";

fn rows(dir: &Path) -> Vec<csv::StringRecord> {
    let mut reader = csv::Reader::from_path(dir.join("episodes.csv")).unwrap();
    let headers = reader.headers().unwrap().clone();
    assert_eq!(
        &headers.iter().collect::<Vec<_>>()[..8],
        [
            "episode",
            "explored_kp",
            "explored_ti",
            "explored_td",
            "ran_kp",
            "ran_ti",
            "ran_td",
            "ran_samples"
        ]
    );
    reader.records().map(Result::unwrap).collect()
}

#[test]
fn a_refused_and_switched_episode_records_the_projection_that_ran() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("strict.toml");
    std::fs::write(&config, STRICT_LOOP).unwrap();
    let out = dir.path().join("run");
    let run = pidtune(&[
        "tune",
        "--config",
        config.to_str().unwrap(),
        "--episodes",
        "20",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let rows = rows(&out);
    // Columns: 8 implemented_kp, 13 switched, 14 switch_sample, 16 refused.
    let both: Vec<_> = rows
        .iter()
        .filter(|r| &r[16] == "true" && &r[13] == "true")
        .collect();
    assert!(both.len() >= 5, "{} refused and switched", both.len());
    for row in both {
        let (explored, ran, implemented) = (&row[1], &row[4], &row[8]);
        assert_ne!(ran, explored, "a refused proposal never runs");
        assert_ne!(ran, implemented, "the baseline ran only after the switch");
        assert_eq!(&row[7], &row[14], "ran until the switch");
        // Checked independently: those gains, run alone under the same
        // supervisor, switch at that sample with that cost.
        let v = json(&[
            "simulate",
            "--kp",
            &row[4],
            "--ti",
            &row[5],
            "--td",
            &row[6],
            "--u-min",
            "-20",
            "--u-max",
            "100",
            "--supervisor",
            "--r-bmk",
            "5",
            "--json",
        ]);
        assert_eq!(v["switched_at"].to_string(), row[7].to_string(), "{row:?}");
        assert_eq!(
            v["mse"].as_f64().unwrap() as f32,
            row[12].parse::<f32>().unwrap()
        );
    }
    // An episode that did not switch ran its gains for all T samples.
    assert!(
        rows.iter()
            .filter(|r| &r[13] == "false")
            .all(|r| &r[7] == "200")
    );
}

fn refs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn the_gains_that_ran_survive_a_kill_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("strict.toml");
    std::fs::write(&config, STRICT_LOOP).unwrap();
    let args = |out: &Path| {
        vec![
            "tune".to_string(),
            "--config".into(),
            config.to_str().unwrap().into(),
            "--episodes".into(),
            "400".into(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ]
    };
    let whole = dir.path().join("whole");
    let whole_args = args(&whole);
    let run = pidtune(&refs(&whole_args));
    assert!(run.status.success());
    let cut = dir.path().join("cut");
    let cut_args = args(&cut);
    super::data_loss::kill_when_journaled(&refs(&cut_args), &cut.join("episodes.journal"), 1 << 16);
    let resumed = pidtune(&["tune", "--resume", cut.to_str().unwrap()]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    assert_eq!(rows(&cut), rows(&whole));
    assert!(
        rows(&cut)
            .iter()
            .any(|r| &r[16] == "true" && &r[13] == "true")
    );
}

#[test]
fn a_simulated_run_says_its_plant_is_its_model() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run = pidtune(&[
        "tune",
        "--preset",
        "safe-bo",
        "--episodes",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        stdout.contains("measured on the plant = predicted on the model"),
        "{stdout}"
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let basis = &summary["basis"];
    assert_eq!(basis["same_plant"], true);
    let listed = |k: &str| -> Vec<String> {
        basis[k]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().split('.').next().unwrap().to_string())
            .collect()
    };
    let (measured, predicted) = (listed("measured"), listed("predicted"));
    // Every figure of the summary is labelled, once.
    for key in summary.as_object().unwrap().keys() {
        let settings = [
            "case",
            "preset",
            "seed",
            "episodes",
            "supervised",
            "not_exported",
            "max_ms",
            "max_spectral_radius",
            "shield_model",
            "wall_s",
            "tuner_ms",
            "pretraining",
            "basis",
            "loop",
            "config",
        ];
        if settings.contains(&key.as_str()) {
            continue;
        }
        let n = measured
            .iter()
            .chain(&predicted)
            .filter(|k| *k == key)
            .count();
        assert!(n >= 1, "{key} is neither measured nor predicted");
        assert!(
            !(measured.contains(key) && predicted.contains(key)) || key == "best",
            "{key} is both"
        );
    }
}

#[test]
fn identify_writes_the_sample_time_at_the_records_resolution() {
    let dir = tempfile::tempdir().unwrap();
    let model = sim::PlantModel::fopdt(2.0, 10.0, 3.0).unwrap();
    for dt in [0.1, 0.05, 0.2] {
        let u: Vec<f64> = (0..400).map(|n| if n >= 5 { 1.0 } else { 0.0 }).collect();
        let y = sim::identify::response(&model, dt, &u).unwrap();
        let mut csv = String::from("t,u,y\n");
        for n in 0..u.len() {
            // As a logger writes it: nine decimals.
            csv.push_str(&format!("{:.9},{},{:.6}\n", n as f64 * dt, u[n], y[n]));
        }
        let record = dir.path().join(format!("step-{dt}.csv"));
        std::fs::write(&record, csv).unwrap();
        let v = json(&["identify", record.to_str().unwrap(), "--json"]);
        assert_eq!(v["sample_time"].as_f64().unwrap(), dt);
        let written =
            std::fs::read_to_string(dir.path().join(format!("step-{dt}.loop.toml"))).unwrap();
        assert!(
            written.lines().any(|l| l == format!("sample_time = {dt}")),
            "{written}"
        );
    }
}
