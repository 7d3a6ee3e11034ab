//! `tune --loop plant:FILE`: the episodes run in the simulator on another
//! loop file's `[plant]`, a process the loop's model is not, while the
//! constraint, the shield and the optimum stay on the loop's model (set).

use super::{assert_refused, json};
use std::path::Path;

const MODEL: &str =
    "[plant]\nkind = \"fopdt\"\ngain = 2.0\ntime_constant = 10.0\ndead_time = 1.0\n";
/// The process: a second-order lag the FOPDT model does not describe.
const PROCESS: &str =
    "[plant]\nkind = \"tf\"\nnum = [2.0]\nden = [20.0, 12.0, 1.0]\ndead_time = 0.5\n";
const LOOP: &str = "\n[loop]\nsample_time = 0.5\nsetpoint = 5.0\nu_limits = [0.0, 100.0]\n";

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

fn text(v: &serde_json::Value) -> String {
    v.as_f64().unwrap().to_string()
}

#[test]
fn episodes_on_another_plant_are_measured_there() {
    let dir = tempfile::tempdir().unwrap();
    let model = write(dir.path(), "model.toml", &format!("{MODEL}{LOOP}"));
    let process = write(dir.path(), "process.toml", &format!("{PROCESS}{LOOP}"));
    let out = dir.path().join("run");
    let summary = json(&[
        "tune",
        "--config",
        &model,
        "--tuner",
        "safe-bo",
        "--episodes",
        "6",
        "--loop",
        &format!("plant:{process}"),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let basis = &summary["basis"];
    assert_eq!(basis["same_plant"], false, "{basis}");
    assert!(
        basis["plant"].as_str().unwrap().contains("process.toml"),
        "{basis}"
    );
    // The best episode's cost is the process's, not the model's: the same
    // gains simulated on each (with the run's loop) give those two costs.
    let best = &summary["best"];
    let on = |file: &str| {
        json(&[
            "simulate",
            "--config",
            file,
            "--kp",
            &text(&best["kp"]),
            "--ti",
            &text(&best["ti"]),
            "--td",
            &text(&best["td"]),
            "--samples",
            summary["loop"]["description"]
                .as_str()
                .unwrap()
                .split("T = ")
                .nth(1)
                .unwrap()
                .split(',')
                .next()
                .unwrap(),
            "--json",
        ])["mse"]
            .as_f64()
            .unwrap()
    };
    let measured = best["mse"].as_f64().unwrap();
    let (on_process, on_model) = (on(&process), on(&model));
    assert!(
        (measured / on_process - 1.0).abs() < 1e-5,
        "best {measured}, on the process {on_process}"
    );
    assert!(
        (measured / on_model - 1.0).abs() > 1e-2,
        "the model gives {on_model} too"
    );
    // The run resumes on the same process: run.json keeps --loop.
    let args: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(args["loop"], format!("plant:{process}"));
}

#[test]
fn a_stand_in_without_a_plant_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let model = write(dir.path(), "model.toml", &format!("{MODEL}{LOOP}"));
    let empty = write(dir.path(), "empty.toml", "[supervisor]\nlambda = 1.0\n");
    let out = dir.path().join("run");
    assert_refused(
        &[
            "tune",
            "--config",
            &model,
            "--loop",
            &format!("plant:{empty}"),
            "--out",
            out.to_str().unwrap(),
        ],
        "needs a [plant] table",
    );
    assert!(!out.exists(), "nothing written for a refused run");
    assert_refused(
        &["tune", "--config", &model, "--loop", "plant:"],
        "plant:FILE",
    );
}
