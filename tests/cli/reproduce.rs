//! `pidtune reproduce`: the paper's experiments and their report.

use super::{is_png, pidtune};
use serde_json::Value;
use std::process::Command;

#[test]
fn a_reduced_reproduce_writes_every_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    let report = dir.path().join("REPRODUCTION.md");
    let run = pidtune(&[
        "reproduce",
        "--out",
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--seeds",
        "1",
        "--episodes",
        "40",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let progress = String::from_utf8_lossy(&run.stderr);
    for step in [
        "case 1",
        "case 2",
        "classical tuning rules",
        "adaptivity",
        "report",
    ] {
        assert!(
            progress.contains(step),
            "no progress line for {step}: {progress}"
        );
    }
    let figures = [
        "case1/learning_curve.png",
        "case1/map.png",
        "case1/gains.png",
        "case1/episodes.png",
        "case2/learning_curves.png",
        "case2/implemented_map.png",
        "case2/worst_episodes.png",
        "case2/last_episodes.png",
        "rules/responses.png",
        "rules/mse.png",
        "adaptivity/rewards.png",
        "adaptivity/rewards_zoom.png",
        "adaptivity/final_responses.png",
        "adaptivity/evolution.png",
    ];
    for figure in figures {
        assert!(is_png(&out.join(figure)), "{figure}");
    }
    for data in [
        "case1/summary.json",
        "case2-supervised/summary.json",
        "case2-unsupervised/summary.json",
        "rules/rules.json",
        "adaptivity/adaptivity.json",
    ] {
        let text = std::fs::read_to_string(out.join(data)).unwrap();
        serde_json::from_str::<Value>(&text).unwrap_or_else(|e| panic!("{data}: {e}"));
    }
    for data in [
        "case1/episodes-seed1.csv",
        "case2-supervised/episodes-seed1.csv",
        "adaptivity/adaptivity-seed1.csv",
    ] {
        let text = std::fs::read_to_string(out.join(data)).unwrap();
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        assert!(reader.records().all(|r| r.is_ok()), "{data}");
        assert!(text.lines().count() > 10, "{data}");
    }
    let markdown = std::fs::read_to_string(&report).unwrap();
    assert!(markdown.contains("pidtune reproduce"));
    assert!(markdown.contains("| claim (paper) |"));
    for figure in figures {
        assert!(
            markdown.contains(&format!("results/{figure}")),
            "report does not show {figure}"
        );
    }
    // What changes from run to run (wall times, the commit) is in
    // timing.json alone: a rerun rewrites every other file byte for byte.
    assert!(!markdown.contains("from commit"));
    let case1 = std::fs::read_to_string(out.join("case1/summary.json")).unwrap();
    assert!(!case1.contains("wall_s") && !case1.contains("tuner_ms"));
    let timing: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timing/timing.json")).unwrap())
            .unwrap();
    assert!(
        timing["case1"]["wall_s"].as_f64().unwrap() > 0.0,
        "{timing}"
    );
    assert!(
        timing["case1"]["runs"][0]["tuner_ms"].is_object(),
        "{timing}"
    );
    let snapshot = || {
        let mut files = std::collections::BTreeMap::new();
        let mut stack = vec![out.clone()];
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path == out.join("timing") {
                    // The timing and its record change on every run.
                } else if path.is_dir() {
                    stack.push(path);
                } else {
                    files.insert(path.clone(), std::fs::read(&path).unwrap());
                }
            }
        }
        files.insert(report.clone(), std::fs::read(&report).unwrap());
        files
    };
    let first = snapshot();
    // What it wrote is what it checks before it starts (its outputs),
    // each recorded in its folder's record, which vouches for it.
    let settings = trainer::experiments::Settings {
        out: out.clone(),
        report: report.clone(),
        seeds: 1,
        episodes: 40,
    };
    let declared: std::collections::BTreeSet<_> = trainer::experiments::outputs(&settings)
        .into_iter()
        .filter(|p| !p.starts_with(out.join("timing")))
        .collect();
    let written: std::collections::BTreeSet<_> = first
        .keys()
        .filter(|p| p.file_name().unwrap() != trainer::fs::RECORD)
        .cloned()
        .collect();
    assert_eq!(declared, written);
    for path in &written {
        assert_eq!(
            trainer::fs::foreign(path).unwrap(),
            None,
            "{}",
            path.display()
        );
    }
    let again = pidtune(&[
        "reproduce",
        "--out",
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--seeds",
        "1",
        "--episodes",
        "40",
    ]);
    assert!(again.status.success());
    let second = snapshot();
    assert_eq!(
        first.keys().collect::<Vec<_>>(),
        second.keys().collect::<Vec<_>>()
    );
    for (path, bytes) in &first {
        assert!(
            second[path] == *bytes,
            "{} changed on a rerun",
            path.display()
        );
    }
}

#[test]
fn reproduce_into_another_directory_leaves_the_repository_report_alone() {
    // `reproduce --out DIR` rewrote docs/results/REPRODUCTION.md of the current
    // directory.
    let cwd = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args([
            "reproduce",
            "--out",
            "elsewhere",
            "--seeds",
            "1",
            "--episodes",
            "20",
        ])
        .current_dir(cwd.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(cwd.path().join("elsewhere/REPRODUCTION.md").exists());
    assert!(!cwd.path().join("docs").exists());
}
