//! The `pidtune` binary end to end: arguments, JSON, files, exit codes.
//! One module per concern beside this file; the helpers here are theirs.

mod adversarial;
mod audit;
mod data_loss;
mod defaults;
mod model_set;
mod real_logs;
mod stand_in;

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

/// Runs `args`, which must be refused: exit 2, and `says` on stderr.
fn assert_refused(args: &[&str], says: &str) {
    let out = pidtune(args);
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(says), "{args:?}: {stderr}");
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
        &["simulate", "--config", "/nonexistent/loop.toml"],
        &["simulate", "--r-bmk", "-1", "--supervisor"],
        &["simulate", "--plant-gain", "0"],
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

#[test]
fn tune_writes_a_run_that_the_core_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let out_s = out.to_str().unwrap();
    let v = json(&[
        "tune",
        "--episodes",
        "150",
        "--seed",
        "4",
        "--out",
        out_s,
        "--json",
    ]);
    for key in [
        "case",
        "preset",
        "seed",
        "episodes",
        "final",
        "best",
        "switches",
        "implemented_unstable_heuristic",
        "implemented_unstable_exact",
        "min_reward",
        "wall_s",
        "optimum",
    ] {
        assert!(v.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(
        (v["case"].as_u64(), v["preset"].as_str(), v["seed"].as_u64()),
        (Some(2), Some("default"), Some(4))
    );
    // The paper's loop keeps the paper's unconstrained objective.
    assert!(v["max_ms"].is_null());
    assert_eq!(v["refused"], 0);
    // One measure for every tuner: from episodes_to_2pct on, every
    // deployable gain set costs within 2 % of the optimum.
    assert_eq!(v["plant_time_s"], 150.0 * 200.0 * 1.0);
    let limit = 1.02 * v["optimum"]["mse"].as_f64().unwrap();
    let deployed: Vec<f64> = csv::Reader::from_path(out.join("episodes.csv"))
        .unwrap()
        .records()
        .map(|r| r.unwrap()[20].parse().unwrap())
        .collect();
    let expected = match deployed.iter().rposition(|&m| m > limit) {
        None => Some(0),
        Some(last) if last + 1 < deployed.len() => Some(last + 1),
        Some(_) => None,
    };
    assert_eq!(v["episodes_to_2pct"].as_u64().map(|k| k as usize), expected);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary, v);

    // The gain table decodes in the core and holds the final gains.
    let bytes = std::fs::read(out.join("gains.bin")).unwrap();
    let table = pid_core::GainTable::<4>::decode(&bytes).expect("table accepted by pid-core");
    let gains = table.gains_at(0.3).unwrap();
    assert_eq!(gains.kp(), v["final"]["kp"].as_f64().unwrap() as f32);
    assert_eq!(gains.ti(), v["final"]["ti"].as_f64().unwrap() as f32);
    assert_eq!(gains.td(), v["final"]["td"].as_f64().unwrap() as f32);
    assert_eq!(table.baseline(), sim::paper_baseline());

    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    assert_eq!(csv.lines().count(), 151);
    assert!(csv.starts_with("episode,explored_kp,explored_ti,explored_td,ran_kp,ran_ti,ran_td,ran_samples,implemented_kp,implemented_ti,implemented_td,reward,mse,switched,switch_sample,noise_std"));
    for figure in ["learning_curve.png", "gains.png", "map.png", "episodes.png"] {
        assert!(is_png(&out.join(figure)), "{figure}");
    }
    let rust = std::fs::read_to_string(out.join("gains.rs")).unwrap();
    assert!(rust.contains(&format!("pub const GAIN_TABLE: [u8; {}]", bytes.len())));
    let header = std::fs::read_to_string(out.join("gains.h")).unwrap();
    assert!(header.contains(&format!("#define PIDTUNE_GAIN_TABLE_LEN {}", bytes.len())));
    // Both exports carry the loop's constants beside the bytes: the
    // paper's Δt = 1 s, Case 2 limits, R_bmk = 15, and the law's form.
    assert!(rust.contains("pub const SAMPLE_TIME: f32 = 1.0;"), "{rust}");
    assert!(rust.contains("pub const U_MIN: f32 = -20.0;"), "{rust}");
    assert!(rust.contains("pub const R_BMK: f32 = 15.0;"), "{rust}");
    assert!(rust.contains("derivative on the measurement"));
    // The header compiles, and its constants are the table's.
    if std::process::Command::new("cc")
        .arg("--version")
        .output()
        .is_ok()
    {
        let program = out.join("main.c");
        std::fs::write(
            &program,
            "#include <stdio.h>\n#include \"gains.h\"\nint main(void) { printf(\"%g %g %g %g %s %u\", \
             PIDTUNE_SAMPLE_TIME, PIDTUNE_U_MIN, PIDTUNE_U_MAX, PIDTUNE_R_BMK, PIDTUNE_RULE, \
             PIDTUNE_EPISODE_LEN); return PIDTUNE_GAIN_TABLE[0] == 0; }\n",
        )
        .unwrap();
        let binary = out.join("main");
        let built = std::process::Command::new("cc")
            .args(["-Wall", "-Werror", "-o"])
            .arg(&binary)
            .arg(&program)
            .output()
            .unwrap();
        assert!(
            built.status.success(),
            "{}",
            String::from_utf8_lossy(&built.stderr)
        );
        let ran = std::process::Command::new(&binary).output().unwrap();
        assert_eq!(
            String::from_utf8_lossy(&ran.stdout),
            "1 -20 100 15 paper 200"
        );
        std::fs::remove_file(&binary).unwrap();
        std::fs::remove_file(&program).unwrap();
    }

    // Same seed, same episodes.csv byte for byte.
    let again = dir.path().join("again");
    json(&[
        "tune",
        "--episodes",
        "150",
        "--seed",
        "4",
        "--out",
        again.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        std::fs::read(out.join("episodes.csv")).unwrap(),
        std::fs::read(again.join("episodes.csv")).unwrap()
    );

    // export and inspect
    let table_path = out.join("gains.bin");
    let table_s = table_path.to_str().unwrap();
    let exported = json(&["export", "--table", table_s, "--format", "json"]);
    assert_eq!(exported["entries"][0]["kp"], v["final"]["kp"]);
    let rust_out = pidtune(&["export", "--table", table_s, "--format", "rust"]);
    assert_eq!(String::from_utf8(rust_out.stdout).unwrap(), rust);
    let c_out = pidtune(&["export", "--table", table_s, "--format", "c"]);
    assert_eq!(String::from_utf8(c_out.stdout).unwrap(), header);
    let inspected = pidtune(&["inspect", table_s]);
    assert!(inspected.status.success());
    assert!(String::from_utf8_lossy(&inspected.stdout).contains("checksum valid"));

    let mut corrupted = bytes.clone();
    corrupted[80] ^= 0x40;
    let bad = dir.path().join("bad.bin");
    std::fs::write(&bad, corrupted).unwrap();
    let refused = pidtune(&["inspect", bad.to_str().unwrap()]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("checksum mismatch"));
}

#[test]
fn tune_with_several_seeds_reports_the_distribution() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("seeds");
    let v = json(&[
        "tune",
        "--case",
        "1",
        "--episodes",
        "40",
        "--seeds",
        "1..3",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["seeds"].as_array().unwrap().len(), 3);
    for key in ["final_mse", "gap_to_optimum_pct", "switches"] {
        for stat in ["median", "min", "max"] {
            assert!(v[key][stat].as_f64().is_some(), "{key}.{stat}");
        }
    }
    for seed in 1..=3 {
        assert!(out.join(format!("seed-{seed}/gains.bin")).exists());
    }
}

/// The paper's loop, Case 2: the same seed implements unstable gains
/// without the shield, none with it; refused rows never ran.
#[test]
fn the_shield_refuses_every_proposal_it_cannot_prove_stable() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, shield: &[&str]| {
        let out = dir.path().join(name);
        let base = [
            "tune",
            "--case",
            "2",
            "--preset",
            "model-free",
            "--episodes",
            "300",
        ];
        let v = json(
            &[
                &base[..],
                // A seed whose open run implements unstable gains.
                &["--seed", "4", "--json", "--out", out.to_str().unwrap()],
                shield,
            ]
            .concat(),
        );
        (v, out)
    };
    let (open, _) = run("open", &[]);
    assert!(open["implemented_unstable_exact"].as_u64().unwrap() > 0);
    assert!(open["max_spectral_radius"].is_null());
    let (shielded, out) = run("shielded", &["--shield"]);
    assert_eq!(shielded["implemented_unstable_exact"], 0);
    assert_eq!(shielded["implemented_unstable_heuristic"], 0);
    let bound = shielded["max_spectral_radius"].as_f64().unwrap();
    assert!((bound - (-0.1f64 / 200.0).exp()).abs() < 1e-12);
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let refused = csv
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(16) == Some("true"))
        .count();
    assert!(refused > 0);
    assert_eq!(refused as u64, shielded["refused"].as_u64().unwrap());
    assert_refused(&["tune", "--shield", "--no-shield"], "cannot be used with");
    let config = dir.path().join("contradiction.toml");
    std::fs::write(
        &config,
        "[tuning]\nshield = true\nrequire_stability = false\n",
    )
    .unwrap();
    assert_refused(
        &["tune", "--config", config.to_str().unwrap()],
        "contradict",
    );
    std::fs::write(&config, "[tuning]\nshield_margin = 0.02\n").unwrap();
    assert_refused(
        &["tune", "--config", config.to_str().unwrap()],
        "refuses the baseline itself",
    );
    std::fs::write(&config, "[tuning]\nshield_model = \"guessed\"\n").unwrap();
    assert_refused(
        &["tune", "--config", config.to_str().unwrap()],
        "use given or identified",
    );
    // On a model identified from the noisy baseline episode: its fit is
    // reported, and the margin is one decay per episode.
    let identified = dir.path().join("identified.toml");
    std::fs::write(
        &identified,
        "[loop]\nnoise_std = 0.15\n[tuning]\nshield = true\nshield_model = \"identified\"\n",
    )
    .unwrap();
    let out = dir.path().join("on-identified");
    let v = json(&[
        "tune",
        "--config",
        identified.to_str().unwrap(),
        "--case",
        "1",
        "--preset",
        "model-free",
        "--episodes",
        "300",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    // The paper's plant has two equal lags (ζ = 1): the SOPDT and the
    // oscillatory fit at ζ ≈ 1 describe it alike.
    let shield_model = v["shield_model"].as_str().unwrap();
    assert!(
        shield_model.starts_with("sopdt: K 0.30")
            || shield_model.starts_with("oscillatory: K 0.30"),
        "{}",
        v["shield_model"]
    );
    assert_eq!(v["implemented_unstable_exact"], 0);
    assert!(v["max_spectral_radius"].as_f64().unwrap() < (-0.5f64 / 200.0).exp());
}

/// A rule other than the paper's, end to end: the map audits it, the run
/// stores it in a version 2 table that the core reads back with its rule,
/// and bad rule keys are refused before any work.
#[test]
fn a_supervisor_rule_runs_from_the_command_line_to_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let map = json(&[
        "map",
        "--case",
        "1",
        "--rule",
        "divergence",
        "--json",
        "--out",
        dir.path().join("map").to_str().unwrap(),
    ]);
    let audit = &map["rule_audit"];
    assert_eq!(audit["rule"], "divergence");
    let paper = json(&[
        "map",
        "--case",
        "1",
        "--json",
        "--out",
        dir.path().join("paper").to_str().unwrap(),
    ]);
    let never = |a: &Value| a["unstable_never_switched"].as_u64().unwrap();
    assert!(never(audit) < never(&paper["rule_audit"]) / 10, "{audit}");
    let run = dir.path().join("run");
    let tune = json(&[
        "tune",
        "--case",
        "2",
        "--preset",
        "safe-bo",
        "--episodes",
        "20",
        "--rule",
        "combined",
        "--json",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert_eq!(tune["exported"], true);
    let bytes = std::fs::read(run.join("gains.bin")).unwrap();
    let view = pid_core::GainTableView::new(&bytes).unwrap();
    assert_eq!(
        (view.version(), view.rule().kind),
        (2, pid_core::RuleKind::Combined)
    );
    let config = supervisor_core::SupervisorConfig::from_table(&view).unwrap();
    assert!(matches!(config.rule(), supervisor_core::Rule::Combined(..)));
    let shown = String::from_utf8_lossy(
        &pidtune(&["inspect", run.join("gains.bin").to_str().unwrap()]).stdout,
    )
    .into_owned();
    assert!(shown.contains("rule combined"), "{shown}");
    // The loop's rule must match the table's.
    assert_refused(
        &[
            "export",
            "--table",
            run.join("gains.bin").to_str().unwrap(),
            "--format",
            "c",
            "--rule",
            "paper",
        ],
        "supervisor rule",
    );
    let config = dir.path().join("bad.toml");
    for (text, says) in [
        ("[supervisor]\nrule = \"fast\"\n", "unknown rule 'fast'"),
        (
            "[supervisor]\ndivergence_rises = 3\n",
            "need rule = \"divergence\"",
        ),
        (
            "[supervisor]\nrule = \"divergence\"\ndivergence_decay = 2\n",
            "divergence_",
        ),
        (
            "[supervisor]\nrule = \"trajectory\"\n[loop]\nsamples = 20\n",
            "needs loop.samples ≥ 32",
        ),
    ] {
        std::fs::write(&config, text).unwrap();
        assert_refused(&["simulate", "--config", config.to_str().unwrap()], says);
    }
}

#[test]
fn tune_refuses_bad_configs_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("bad.toml");
    for (text, key) in [
        ("[agent]\nlearing_rate = 1\n", "learing_rate"),
        ("[agent]\nbatch = 0\n", "agent.batch"),
        ("[supervisor]\nlambda = \"x\"\n", "supervisor.lambda"),
    ] {
        std::fs::write(&config, text).unwrap();
        let out = pidtune(&[
            "tune",
            "--config",
            config.to_str().unwrap(),
            "--out",
            dir.path().join("r").to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(2));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
        assert!(stderr.contains(key), "{stderr}");
    }
    let missing = pidtune(&["tune", "--config", "/nonexistent.toml"]);
    assert_eq!(missing.status.code(), Some(2));
    let preset = pidtune(&["tune", "--preset", "fastest"]);
    assert_eq!(preset.status.code(), Some(2));
}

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
        serde_json::from_str(&std::fs::read_to_string(out.join("timing.json")).unwrap()).unwrap();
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
                if path.is_dir() {
                    stack.push(path);
                } else if path.file_name().unwrap() != "timing.json" {
                    files.insert(path.clone(), std::fs::read(&path).unwrap());
                }
            }
        }
        files.insert(report.clone(), std::fs::read(&report).unwrap());
        files
    };
    let first = snapshot();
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
fn an_interrupted_tune_leaves_a_readable_episodes_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("interrupted");
    let mut child = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args([
            "tune",
            "--episodes",
            "1000000",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("pidtune starts");
    let csv_path = out.join("episodes.csv");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while std::fs::read_to_string(&csv_path).map_or(0, |t| t.lines().count()) < 50 {
        assert!(
            std::time::Instant::now() < deadline,
            "no episodes written in 60 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let text = std::fs::read_to_string(&csv_path).unwrap();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let rows: Vec<csv::StringRecord> = reader
        .records()
        .collect::<Result<_, _>>()
        .expect("every row parses");
    assert!(rows.len() >= 49);
    assert!(text.ends_with('\n'), "the last row is complete");
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[0].parse::<usize>().unwrap(), k);
        assert_eq!(row.len(), 22);
    }
}

/// The example loops of `examples/loops/`: each file holds only `[plant]`
/// and `[loop]`.
const EXAMPLE_LOOPS: [&str; 5] = [
    "fopdt",
    "sopdt",
    "nonminimum-phase",
    "integrating",
    "fractional-delay",
];

fn example(name: &str) -> String {
    format!(
        "{}/../examples/loops/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn every_command_runs_any_plant_from_one_loop_file() {
    let dir = tempfile::tempdir().unwrap();
    for name in EXAMPLE_LOOPS {
        let file = example(name);
        let text = std::fs::read_to_string(&file).unwrap();
        let tables: Vec<&str> = text.lines().filter(|l| l.starts_with('[')).collect();
        assert_eq!(tables, ["[plant]", "[loop]"], "{name}");

        // The derived baseline is stable on the model, and simulate runs it.
        let sim = json(&["simulate", "--config", &file, "--json"]);
        assert!(sim["spectral_radius"].as_f64().unwrap() < 1.0, "{name}");
        // Conservative: a maximum sensitivity near AMIGO's design value 1.4.
        let ms = sim["margins"]["max_sensitivity"].as_f64().unwrap();
        assert!(ms < 1.6, "{name}: Ms {ms}");
        assert!(
            sim["margins"]["gain_margin_db"].as_f64().unwrap() > 6.0,
            "{name}"
        );
        let baseline_mse = sim["mse"].as_f64().unwrap();

        let rules = json(&["rules", "--config", &file, "--json"]);
        assert_eq!(rules["baseline"]["mse"], sim["mse"], "{name}");
        assert!(rules["amigo"]["mse"].as_f64().is_some(), "{name}");

        let out = dir.path().join(format!("map-{name}"));
        let map = json(&[
            "map",
            "--config",
            &file,
            "--case",
            "2",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ]);
        assert!(
            map["baseline_spectral_radius"].as_f64().unwrap() < 1.0,
            "{name}"
        );
        // The paper's rule is "cost > R_bmk with overshoot", R_bmk 1.5× the baseline's cost.
        let r_bmk = map["heuristic_threshold"].as_f64().unwrap();
        assert!((r_bmk / baseline_mse - 1.5).abs() < 1e-5, "{name}: {r_bmk}");
        assert!(
            map["optimum_spectral_radius"].as_f64().unwrap() < 1.0,
            "{name}"
        );

        let run = dir.path().join(format!("tune-{name}"));
        let tune = json(&[
            "tune",
            "--config",
            &file,
            "--out",
            run.to_str().unwrap(),
            "--json",
        ]);
        assert_eq!(tune["optimum"], map["optimum"], "{name}: the same settings");
        assert_eq!(tune["loop"]["baseline_origin"], "derived");
        let gap = tune["gap_to_optimum_pct"].as_f64().unwrap();
        assert!(gap <= 2.0, "{name}: {gap} % from the optimum");
        assert_eq!(tune["exported"], true, "{name}");
        // Tuned under the default robustness constraint Ms ≤ 2, and scored
        // against the optimum under it.
        assert_eq!(tune["max_ms"], 2.0, "{name}");
        for key in ["final", "optimum"] {
            let ms = tune[key]["margins"]["max_sensitivity"].as_f64().unwrap();
            assert!(ms <= 2.0 + 1e-3, "{name}: {key} Ms {ms}");
        }
        assert_eq!(tune["implemented_unstable_exact"], 0, "{name}");
        // Refused proposals never ran: their episode ran admissible gains.
        let csv = std::fs::read_to_string(run.join("episodes.csv")).unwrap();
        let mut reader = csv::Reader::from_reader(csv.as_bytes());
        let refused: Vec<csv::StringRecord> = reader
            .records()
            .map(Result::unwrap)
            .filter(|r| &r[16] == "true")
            .collect();
        assert_eq!(
            refused.len() as u64,
            tune["refused"].as_u64().unwrap(),
            "{name}"
        );
        assert!(!refused.is_empty(), "{name}");
        assert!(
            refused
                .iter()
                .all(|r| r[1] != r[4] || r[2] != r[5] || r[3] != r[6]),
            "{name}"
        );

        let table = run.join("gains.bin");
        let exported = json(&[
            "export",
            "--table",
            table.to_str().unwrap(),
            "--format",
            "json",
            "--config",
            &file,
        ]);
        assert_eq!(exported["entries"][0]["kp"], tune["final"]["kp"], "{name}");
    }
    // A table is checked against the loop it is exported for.
    let fopdt_table = dir.path().join("tune-fopdt/gains.bin");
    let other = pidtune(&[
        "export",
        "--table",
        fopdt_table.to_str().unwrap(),
        "--format",
        "c",
        "--config",
        &example("sopdt"),
    ]);
    assert_eq!(other.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&other.stderr).contains("another loop"));
}

#[test]
fn tune_does_not_export_unsafe_gains_without_force() {
    let dir = tempfile::tempdir().unwrap();
    // Without a robustness constraint a short run ends on unstable gains.
    let file = dir.path().join("free.toml").to_str().unwrap().to_string();
    let text = std::fs::read_to_string(example("fopdt")).unwrap();
    std::fs::write(
        &file,
        format!("{text}\n[tuning]\nmax_ms = inf\nrequire_stability = false\n"),
    )
    .unwrap();
    let run = dir.path().join("short");
    // From scratch: the warm start of `default` would begin at safe gains.
    let tune = |extra: &[&str]| {
        let mut args = vec![
            "tune",
            "--config",
            &file,
            "--preset",
            "model-free",
            "--episodes",
            "10",
            "--out",
            run.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        pidtune(&args)
    };
    let out = tune(&[]);
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("NOT EXPORTED"), "{stdout}");
    assert!(!run.join("gains.bin").exists());
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["exported"], false);
    assert!(summary["final_spectral_radius"].as_f64().unwrap() >= 1.0);
    // The directory holds that run: a second run is refused, and leaves it.
    let refused = tune(&["--force"]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("earlier run"));
    assert!(run.join("summary.json").exists() && !run.join("gains.bin").exists());
    let forced = tune(&["--force", "--replace"]);
    assert!(forced.status.success());
    assert!(run.join("gains.bin").exists());
    // Forced, and said so: on stdout, in summary.json and atop both sources.
    assert!(String::from_utf8_lossy(&forced.stdout).contains(
        "FORCED: the table was written by --force although the final gains are unstable"
    ));
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["exported"], true);
    assert!(
        summary["forced"]
            .as_str()
            .unwrap()
            .contains("unstable on the model"),
        "{summary}"
    );
    for source in ["gains.rs", "gains.h"] {
        let text = std::fs::read_to_string(run.join(source)).unwrap();
        assert!(
            text.lines()
                .next()
                .unwrap()
                .contains("FORCED: written by --force although"),
            "{source}"
        );
    }
}

#[test]
fn loops_the_tool_cannot_run_are_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let loop_file = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path.to_str().unwrap().to_string()
    };
    let lp =
        "[loop]\nsample_time = 1.0\nsamples = 200\nsetpoint = 7.5\nu_limits = [-20.0, 100.0]\n";
    for (name, plant, says) in [
        // The paper's plant with a1 = −1: open-loop unstable, and no PID found.
        (
            "unstable.toml",
            "[plant]\nkind = \"tf\"\nnum = [0.3]\nden = [25.0, -1.0, 1.0]\ndead_time = 10.0\n",
            "no stabilising PID",
        ),
        (
            "biproper.toml",
            "[plant]\nkind = \"tf\"\nnum = [1.0, 1.0]\nden = [1.0, 2.0]\n",
            "strictly proper",
        ),
        // Found by fuzzing: a denominator this ill-scaled made the spectral
        // radius iterate for ever; now refused at once, before the
        // discretisation (whose exponential it would overflow).
        (
            "ill-scaled.toml",
            "[plant]\nkind = \"tf\"\nnum = [-2.0, 1.0]\nden = [320.0, 3.0, 3.4e63, 1.0]\n",
            "too wide to discretise",
        ),
        // Found by fuzzing: 257 delay samples made one simulate take minutes.
        (
            "long-delay.toml",
            "[plant]\nkind = \"fopdt\"\ngain = 2.0\ntime_constant = 10.0\ndead_time = 257.0\n",
            "more than 256",
        ),
        (
            "unstable-baseline.toml",
            "[plant]\nkind = \"fopdt\"\ngain = 2.0\ntime_constant = 10.0\ndead_time = 3.0\n\
             [baseline]\nkp = 9.0\nti = 1.0\ntd = 0.0\n",
            "unstable on the model",
        ),
        (
            "outside.toml",
            "[plant]\nkind = \"fopdt\"\ngain = 2.0\ntime_constant = 10.0\ndead_time = 3.0\n\
             [ranges]\nkp = [0.0, 0.1]\nti = [0.0, 20.0]\ntd = [0.0, 5.0]\n",
            "outside [ranges]",
        ),
    ] {
        let path = loop_file(name, &format!("{plant}{lp}"));
        let out = pidtune(&[
            "tune",
            "--config",
            &path,
            "--out",
            dir.path().join("r").to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.trim_end().lines().count(), 1, "{name}: {stderr}");
        assert!(stderr.contains(says), "{name}: {stderr}");
        assert!(
            !dir.path().join("r/episodes.csv").exists(),
            "{name}: refused before work"
        );
    }
    // Found by fuzzing: the paper's plant (dead time 10 s) at Δt = 1.26 ms
    // is 7937 delay samples; its stability check ran for minutes. Refused at
    // once, as a given plant's is.
    let path = loop_file("paper-short-dt.toml", "[loop]\nsample_time = 0.00126\n");
    let out = pidtune(&["simulate", "--config", &path]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("7937 samples, more than 256"), "{stderr}");
    // 1/(s − 1) is open-loop unstable, yet a PID stabilises it: accepted.
    let path = loop_file(
        "stabilisable.toml",
        "[plant]\nkind = \"tf\"\nnum = [1.0]\nden = [1.0, -1.0]\ndead_time = 0.2\n\
         [loop]\nsample_time = 0.05\nsamples = 200\nsetpoint = 1.0\nu_limits = [-20.0, 20.0]\n",
    );
    let v = json(&["simulate", "--config", &path, "--json"]);
    assert!(v["spectral_radius"].as_f64().unwrap() < 1.0);
}

#[test]
fn a_negative_plant_gain_acts_in_reverse() {
    let dir = tempfile::tempdir().unwrap();
    let mirror = |gain: f64, limits: &str| {
        let path = dir.path().join(format!("k{gain}.toml"));
        std::fs::write(
            &path,
            format!(
                "[plant]\nkind = \"fopdt\"\ngain = {gain:?}\ntime_constant = 10.0\ndead_time = 3.0\n\
                 [loop]\nsample_time = 0.5\nsamples = 200\nsetpoint = 50.0\nu_limits = {limits}\n"
            ),
        )
        .unwrap();
        json(&["simulate", "--config", path.to_str().unwrap(), "--json"])
    };
    let direct = mirror(2.0, "[0.0, 100.0]");
    let reverse = mirror(-2.0, "[-100.0, 0.0]");
    // The same loop mirrored: the same cost and y, the opposite u.
    assert_eq!(direct["mse"], reverse["mse"]);
    assert_eq!(direct["y"], reverse["y"]);
    let (du, ru) = (
        direct["u"].as_array().unwrap(),
        reverse["u"].as_array().unwrap(),
    );
    assert!(
        du.iter()
            .zip(ru)
            .all(|(a, b)| a.as_f64().unwrap() == -b.as_f64().unwrap())
    );
    assert!(direct["mse"].as_f64().unwrap() < 200.0);
}

#[test]
fn runs_started_together_get_their_own_folders() {
    let dir = tempfile::tempdir().unwrap();
    let run = || {
        Command::new(env!("CARGO_BIN_EXE_pidtune"))
            .args(["tune", "--episodes", "5", "--seed", "3"])
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(run);
        let b = s.spawn(run);
        (a.join().unwrap(), b.join().unwrap())
    });
    assert!(a.status.success() && b.status.success());
    let runs: Vec<_> = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .collect();
    assert_eq!(runs.len(), 2);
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

/// An open-loop record of `model`: rest for 5 samples, then a unit step,
/// with Gaussian noise of `noise` × the output's change (seeded).
fn open_loop_record(model: &sim::PlantModel, dt: f64, samples: usize, noise: f64) -> String {
    use rand::SeedableRng;
    use rand_distr::Distribution;
    let u: Vec<f64> = (0..samples)
        .map(|n| if n >= 5 { 1.0 } else { 0.0 })
        .collect();
    let y = sim::identify::response(model, dt, &u).unwrap();
    let change = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let normal = rand_distr::Normal::new(0.0, noise * change).unwrap();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
    let mut csv = String::from("t,u,y\n");
    for n in 0..samples {
        let noisy = y[n] + normal.sample(&mut rng);
        csv.push_str(&format!("{},{},{}\n", n as f64 * dt, u[n], noisy));
    }
    csv
}

#[test]
fn identify_recovers_a_plant_from_a_simulate_record() {
    let dir = tempfile::tempdir().unwrap();
    for (name, gain, tau, theta) in [
        ("fopdt", 2.0, 10.0, 3.0),
        ("fractional-delay", 1.0, 5.0, 2.3),
    ] {
        let record = dir.path().join(format!("{name}.csv"));
        let out = pidtune(&[
            "simulate",
            "--config",
            &example(name),
            "--record",
            record.to_str().unwrap(),
        ]);
        assert!(out.status.success());
        let fitted = dir.path().join(format!("{name}.loop.toml"));
        let v = json(&[
            "identify",
            record.to_str().unwrap(),
            "--out",
            fitted.to_str().unwrap(),
            "--json",
        ]);
        let best = &v["fits"][0];
        assert_eq!(best["kind"], "fopdt", "{name}");
        let rel = |key: &Value, truth: f64| (key.as_f64().unwrap() - truth).abs() / truth;
        assert!(rel(&best["gain"], gain) < 0.02, "{name}: {best}");
        assert!(
            rel(&best["time_constants"][0], tau) < 0.02,
            "{name}: {best}"
        );
        assert!(rel(&best["dead_time"], theta) < 0.02, "{name}: {best}");
        // The loop file it wrote is one every command reads.
        let sim = json(&["simulate", "--config", fitted.to_str().unwrap(), "--json"]);
        assert!(sim["spectral_radius"].as_f64().unwrap() < 1.0);
    }
}

#[test]
fn identify_refuses_bad_records_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let rows = |f: &dyn Fn(usize) -> String| {
        let mut text = String::from("t,u,y\n");
        for n in 0..30 {
            text.push_str(&f(n));
        }
        text
    };
    let cases: [(&str, String, &str); 7] = [
        (
            "constant",
            rows(&|n| format!("{n},0,{}\n", n % 3)),
            "u is 0 in every row",
        ),
        (
            "nan",
            rows(&|n| {
                if n == 7 {
                    "7,1,nan\n".into()
                } else {
                    format!("{n},1,{n}\n")
                }
            }),
            "line 9",
        ),
        (
            "unsorted",
            rows(&|n| format!("{},1,{n}\n", if n == 4 { 2 } else { n })),
            "comes before the row above it",
        ),
        (
            // The repeated row is kept, the missing one is a gap.
            "duplicated",
            rows(&|n| format!("{},1,{n}\n", if n == 4 { 3 } else { n })),
            "t jumps by 2 s",
        ),
        (
            "uneven",
            rows(&|n| format!("{},1,{n}\n", if n < 10 { n as f64 } else { n as f64 * 1.5 })),
            "resample",
        ),
        ("short", "t,u,y\n0,0,0\n1,1,0\n2,1,1\n".into(), "too few"),
        ("header", "time,u,y\n0,0,0\n".into(), "no column 't'"),
    ];
    for (name, text, says) in cases {
        let path = dir.path().join(format!("{name}.csv"));
        std::fs::write(&path, text).unwrap();
        let out = pidtune(&["identify", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.trim_end().lines().count(), 1, "{name}: {stderr}");
        assert!(stderr.contains(says), "{name}: {stderr}");
        assert!(
            !dir.path().join(format!("{name}.loop.toml")).exists(),
            "{name}"
        );
    }
}

/// Tunes on the loop file `identify` writes from a noisy open-loop step of
/// the SOPDT example plant (σ = 5 % of the step), with `extra` flags, and
/// scores the exported gains on the true plant (`examples/loops/sopdt.toml`,
/// which the tuner never saw): their cost, the true plant's optimum under
/// the same `Ms ≤ 2`, and their `Ms` there.
fn tuned_on_identified_scored_on_truth(extra: &[&str]) -> (f64, f64, f64) {
    let dir = tempfile::tempdir().unwrap();
    let truth = sim::PlantModel::sopdt(1.5, 8.0, 3.0, 2.0).unwrap();
    let record = dir.path().join("step.csv");
    std::fs::write(&record, open_loop_record(&truth, 0.5, 300, 0.05)).unwrap();
    let fitted = dir.path().join("fitted.toml");
    json(
        &[
            &[
                "identify",
                record.to_str().unwrap(),
                "--out",
                fitted.to_str().unwrap(),
                "--setpoint",
                "10",
                "--u-limits",
                "-20,40",
                "--samples",
                "240",
                "--json",
            ][..],
            extra,
        ]
        .concat(),
    );
    let run = dir.path().join("run");
    let tuned = json(&[
        "tune",
        "--config",
        fitted.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(tuned["exported"], true, "{}", tuned["not_exported"]);
    let f = &tuned["final"];
    let text = |v: &Value| v.as_f64().unwrap().to_string();
    let on_truth = json(&[
        "simulate",
        "--config",
        &example("sopdt"),
        "--kp",
        &text(&f["kp"]),
        "--ti",
        &text(&f["ti"]),
        "--td",
        &text(&f["td"]),
        "--json",
    ]);
    assert!(on_truth["spectral_radius"].as_f64().unwrap() < 1.0);
    let map = dir.path().join("map");
    let optimum = json(&[
        "map",
        "--config",
        &example("sopdt"),
        "--case",
        "2",
        "--out",
        map.to_str().unwrap(),
        "--json",
    ]);
    let scored = (
        on_truth["mse"].as_f64().unwrap(),
        optimum["optimum"]["mse"].as_f64().unwrap(),
        on_truth["margins"]["max_sensitivity"].as_f64().unwrap(),
    );
    // The figures docs/BENCHMARKS.md quotes (`-- --nocapture` shows them).
    eprintln!(
        "identify {extra:?}: on the true plant MSE {} against its optimum {} ({:+.1} %), Ms {}",
        scored.0,
        scored.1,
        100.0 * (scored.0 / scored.1 - 1.0),
        scored.2
    );
    scored
}

#[test]
fn gains_tuned_on_an_identified_model_are_near_the_true_optimum() {
    // On the identified model alone: near the true plant's optimum.
    let (cost, best, ms) = tuned_on_identified_scored_on_truth(&["--no-model-set"]);
    assert!(
        cost <= 1.05 * best,
        "on the true plant: {cost} vs its optimum {best}"
    );
    assert!(ms <= 2.2, "Ms {ms} on the true plant");
}

#[test]
fn gains_certified_on_the_identified_model_set_hold_on_the_true_plant() {
    // Certified on the fit's confidence region: the true plant lies in it,
    // and the gains hold Ms ≤ 2 there, at a cost: measured 17.7 % above
    // its optimum at this noise (σ = 5 %; docs/LOOP.md).
    let (cost, best, ms) = tuned_on_identified_scored_on_truth(&[]);
    assert!(ms <= 2.0 + 1e-2, "Ms {ms} on the true plant");
    assert!(
        cost <= 1.25 * best,
        "on the true plant: {cost} vs its optimum {best}"
    );
}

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

#[test]
fn safe_bo_tunes_in_tens_of_episodes_without_an_unsafe_episode() {
    let dir = tempfile::tempdir().unwrap();
    let run = |seed: &str, name: &str| {
        let out = dir.path().join(name);
        let v = json(&[
            "tune",
            "--tuner",
            "safe-bo",
            "--episodes",
            "20",
            "--seed",
            seed,
            "--out",
            out.to_str().unwrap(),
            "--json",
        ]);
        (v, std::fs::read(out.join("episodes.csv")).unwrap(), out)
    };
    let (v, csv, out) = run("3", "one");
    assert_eq!(v["config"]["tuner"], "safe-bo");
    assert_eq!(v["exported"], true, "{}", v["not_exported"]);
    assert!(out.join("gains.bin").exists());
    assert!(v["gap_to_optimum_pct"].as_f64().unwrap() <= 1.0);
    assert!(v["episodes_to_2pct"].as_u64().unwrap() <= 20);
    assert!(v["switches"].as_u64().unwrap() <= 2);
    assert_eq!(v["implemented_unstable_exact"], 0);
    assert!(v["tuner_ms"]["last_10_median"].as_f64().unwrap() > 0.0);
    let (_, again, _) = run("3", "again");
    assert_eq!(csv, again, "the same seed gives the same episodes");
    // A loop from a file, Case 1, and the model-free variant.
    let free = dir.path().join("free.toml");
    let text = std::fs::read_to_string(example("sopdt")).unwrap();
    std::fs::write(&free, format!("{text}\n[safe_bo]\nmodel = \"none\"\n")).unwrap();
    let v = json(&[
        "tune",
        "--config",
        free.to_str().unwrap(),
        "--case",
        "1",
        "--tuner",
        "safe-bo",
        "--episodes",
        "30",
        "--out",
        dir.path().join("free").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["config"]["safe_bo"]["model"], "none");
    assert!(
        v["gap_to_optimum_pct"].as_f64().unwrap() <= 3.0,
        "{}",
        v["gap_to_optimum_pct"]
    );
    assert_eq!(v["implemented_unstable_exact"], 0);
}

#[test]
fn tuner_flags_that_disagree_are_refused_before_a_run() {
    for (args, says) in [
        (
            &["tune", "--tuner", "safe-bo", "--preset", "paper"][..],
            "disagrees",
        ),
        (
            &["tune", "--tuner", "ddpg", "--preset", "safe-bo"][..],
            "disagrees",
        ),
        (
            &["tune", "--tuner", "safe-bo", "--episodes", "5000"][..],
            "1..=1000",
        ),
        (&["tune", "--tuner", "bayes"][..], "invalid value"),
        (
            &["compare", "--tuners", "safe-bo,nope"][..],
            "unknown preset",
        ),
        (
            &["suite", "--tuner", "safe-bo", "--episodes", "5000"][..],
            "1..=1000",
        ),
    ] {
        assert_refused(args, says);
    }
}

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

#[test]
fn default_ddpg_is_warm_started_on_the_identified_model_when_it_fits() {
    let dir = tempfile::tempdir().unwrap();
    let v = json(&[
        "tune",
        "--episodes",
        "30",
        "--out",
        dir.path().join("paper").to_str().unwrap(),
        "--json",
    ]);
    let p = &v["pretraining"];
    assert_eq!(p["status"], "ran", "{p}");
    assert!(p["model"].as_str().unwrap().starts_with("sopdt"), "{p}");
    assert!(p["nrmse"].as_f64().unwrap() <= 0.05);
    assert_eq!(p["episodes"], 1500);
    assert_eq!(v["config"]["agent"]["deploy"], "target");
    // Thirty plant episodes: within 2 % from the first, none switched.
    assert!(v["gap_to_optimum_pct"].as_f64().unwrap() <= 2.0);
    assert_eq!(v["episodes_to_2pct"], 0);
    assert_eq!(v["switches"], 0);
    assert_eq!(v["implemented_unstable_exact"], 0);

    // An underdamped plant is fitted by the oscillatory structure: warm
    // started on it.
    let file = dir.path().join("oscillatory.toml");
    std::fs::write(
        &file,
        "[plant]\nkind = \"sopdt\"\ngain = 1.0\nomega = 1.0\nzeta = 0.2\ndead_time = 0.5\n\
         [loop]\nsample_time = 0.1\nsamples = 550\nsetpoint = 1.0\nu_limits = [-5.0, 5.0]\n",
    )
    .unwrap();
    let v = json(&[
        "tune",
        "--config",
        file.to_str().unwrap(),
        "--episodes",
        "3",
        "--out",
        dir.path().join("osc").to_str().unwrap(),
        "--json",
    ]);
    let p = &v["pretraining"];
    assert_eq!(p["status"], "ran", "{p}");
    assert!(
        p["model"].as_str().unwrap().starts_with("oscillatory"),
        "{p}"
    );

    // A strong non-minimum-phase zero is outside the fitted structures: no
    // warm start.
    let file = dir.path().join("nonminimum-phase.toml");
    std::fs::write(
        &file,
        "[plant]\nkind = \"tf\"\nnum = [-3.0, 1.0]\nden = [1.0, 3.0, 3.0, 1.0]\n\
         [loop]\nsample_time = 0.1\nsamples = 550\nsetpoint = 1.0\nu_limits = [-5.0, 5.0]\n",
    )
    .unwrap();
    let v = json(&[
        "tune",
        "--config",
        file.to_str().unwrap(),
        "--episodes",
        "3",
        "--out",
        dir.path().join("nmp").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["pretraining"]["status"], "skipped");
    assert!(
        v["pretraining"]["reason"]
            .as_str()
            .unwrap()
            .contains("NRMSE"),
        "{}",
        v["pretraining"]
    );

    // Asked for none: none.
    let none = dir.path().join("none.toml");
    std::fs::write(&none, "[agent]\npretrain_episodes = 0\n").unwrap();
    let v = json(&[
        "tune",
        "--config",
        none.to_str().unwrap(),
        "--episodes",
        "3",
        "--out",
        dir.path().join("none").to_str().unwrap(),
        "--json",
    ]);
    assert!(v["pretraining"].is_null());

    // Bad values are refused before a run, naming the key.
    for (text, says) in [
        (
            "[agent]\npretrain_episodes = 100000000\n",
            "agent.pretrain_episodes",
        ),
        ("[agent]\ndeploy = \"best\"\n", "agent.deploy"),
    ] {
        let bad = dir.path().join("bad.toml");
        std::fs::write(&bad, text).unwrap();
        assert_refused(&["tune", "--config", bad.to_str().unwrap()], says);
    }
}

#[test]
fn inputs_that_are_not_regular_files_are_refused_without_blocking() {
    // A FIFO blocked `inspect` and `--config` until a writer came;
    // /dev/zero read until memory ran out.
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let fifo = fifo.to_str().unwrap();
    for args in [
        &["inspect", fifo][..],
        &["tune", "--config", fifo][..],
        &["inspect", "/dev/zero"][..],
    ] {
        assert_refused(args, "is not a regular file");
    }
}

#[test]
fn a_full_stdout_is_an_error_not_a_panic() {
    // `pidtune export > gains.h` on a full disk exited 101 with a panic.
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = pidtune(&["tune", "--episodes", "2", "--out", run.to_str().unwrap()]);
    assert!(out.status.success());
    let table = run.join("gains.bin");
    let table = table.to_str().unwrap();
    for args in [
        &["export", "--table", table, "--format", "c"][..],
        &["inspect", table][..],
        &["rules"][..],
    ] {
        let full = std::fs::File::create("/dev/full").unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_pidtune"))
            .args(args)
            .stdout(full)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("<stdout>") && !stderr.contains("panicked"),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn reproduce_into_another_directory_leaves_the_repository_report_alone() {
    // `reproduce --out DIR` rewrote docs/REPRODUCTION.md of the current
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

#[test]
fn gains_the_controller_cannot_run_are_refused_before_a_run() {
    // They ran the baseline in their place: `simulate` printed the requested
    // gains' margins beside the baseline's MSE, `tune` over [0, 1e38] ran
    // the baseline every episode with `switched=false` in its rows.
    assert_refused(
        &["simulate", "--kp", "1e38", "--ti", "1e-38", "--td", "1e38"],
        "Kp·Δt/τI overflows",
    );
    // r = 1e38 reported MSE 0.0 under the supervisor.
    assert_refused(
        &["simulate", "--setpoint", "1e38", "--supervisor"],
        "key 'loop.setpoint' must lie within",
    );
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("wide.toml");
    std::fs::write(
        &file,
        "[ranges]\nkp = [0, 1e38]\nti = [0, 1e38]\ntd = [0, 1e38]\n",
    )
    .unwrap();
    let run = dir.path().join("run");
    assert_refused(
        &[
            "tune",
            "--config",
            file.to_str().unwrap(),
            "--out",
            run.to_str().unwrap(),
        ],
        "[ranges] reach gains that do not fit",
    );
    assert!(!run.exists(), "nothing written for a refused run");
}

#[test]
fn an_output_into_a_missing_directory_is_named_plainly() {
    // The figure backend's refusal was a debug dump of an `ImageError`.
    assert_refused(
        &["simulate", "--plot", "/nonexistent/dir/episode.png"],
        "error: --plot /nonexistent/dir/episode.png: its directory /nonexistent/dir: No such file or directory",
    );
}

#[test]
fn tables_of_any_size_the_format_allows_are_read() {
    // `inspect` and `export` refused valid tables of more than 256 entries.
    use pid_core::{GainTable, Gains, OutputLimits, ParamRanges, SupervisorSettings, TableEntry};
    let gains = Gains::new(4.56, 8.85, 5.9).unwrap();
    let entries: Vec<TableEntry> = (0..300u16)
        .map(|k| TableEntry {
            schedule: f32::from(k),
            gains,
        })
        .collect();
    let table = GainTable::<300>::new(
        1.0,
        OutputLimits::new(-20.0, 100.0).unwrap(),
        ParamRanges::PAPER,
        gains,
        SupervisorSettings {
            benchmark_mse: 15.0,
            lambda: 1.0,
            episode_len: 200,
        },
        &entries,
    )
    .unwrap();
    let mut bytes = vec![0; table.encoded_len()];
    table.encode(&mut bytes).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.bin");
    std::fs::write(&path, &bytes).unwrap();
    let path = path.to_str().unwrap();
    let out = pidtune(&["inspect", path]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("entry 299: schedule 299"));
    let v = json(&["export", "--table", path, "--format", "json"]);
    assert_eq!(v["entries"].as_array().unwrap().len(), 300);
    assert_eq!(v["bytes"], bytes.len());
}

/// A small tmpfs, unmounted when dropped; `None` where mounting is not
/// permitted (not root, no tmpfs).
struct SmallDisk(std::path::PathBuf);

impl SmallDisk {
    fn mount(at: &Path, kib: u32) -> Option<Self> {
        std::fs::create_dir_all(at).ok()?;
        let size = format!("size={kib}k");
        let mounted = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &size, "tmpfs"])
            .arg(at)
            .output()
            .ok()?;
        mounted.status.success().then(|| Self(at.to_path_buf()))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_leaves_no_partial_output_under_a_final_name() {
    let dir = tempfile::tempdir().unwrap();
    let at = dir.path().join("disk");
    // The disk fills at different points of the run: in episodes.csv, in
    // the figures, after them.
    for kib in [32, 400, 900] {
        let Some(_disk) = SmallDisk::mount(&at, kib) else {
            eprintln!(
                "mount not permitted here: the injected write error of app::output's tests stands in"
            );
            return;
        };
        let run = at.join("run");
        let out = pidtune(&["tune", "--episodes", "300", "--out", run.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{kib} KiB");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("No space left"),
            "{kib} KiB"
        );
        assert!(
            !run.join("summary.json").exists(),
            "{kib} KiB: no finished run claimed"
        );
        for entry in std::fs::read_dir(&run).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            assert!(
                !name.starts_with('.') || name == ".pidtune-lock",
                "{kib} KiB: {name} left"
            );
            let bytes = std::fs::read(&path).unwrap();
            if name.ends_with(".png") {
                assert!(
                    is_png(&path) && bytes.ends_with(b"IEND\xaeB`\x82"),
                    "{kib} KiB: {name} truncated"
                );
            }
            if name == "gains.bin" {
                assert!(
                    pidtune(&["inspect", path.to_str().unwrap()])
                        .status
                        .success()
                );
            }
        }
    }
}

/// The hardening issue's refusals of sizes and values, each before any
/// work: one line, exit 2, nothing written (`scripts/adversarial` reruns
/// them with the rest).
#[test]
fn absurd_sizes_and_values_are_refused_before_a_run() {
    let dir = tempfile::tempdir().unwrap();
    let layers = format!("[agent]\nhidden = [{}4096]\n", "4096, ".repeat(63));
    let cases: [(&str, &str); 12] = [
        // Each size within its bound, together gigabytes of activations.
        ("[agent]\nbatch = 65536\nhidden = [2048, 2048]\n", "MiB"),
        ("[agent]\nbuffer = 10000000000\n", "agent.buffer"),
        ("[agent]\nbatch = 100000000000\n", "agent.batch"),
        (&layers, "agent.hidden"),
        ("[loop]\nsamples = 50000000\n", "loop.samples"),
        (
            "[agent]\nupdates_per_episode = 1000000000000\n",
            "agent.updates_per_episode",
        ),
        (
            "[agent]\nupdates_per_episode = 0\n",
            "0 would train nothing",
        ),
        (
            "[ranges]\nkp = [0, 1]\nti = [0, 15]\ntd = [0, 10]\n",
            "lies outside [ranges]",
        ),
        (
            "[ranges]\nkp = [0, 10]\nti = [0, 1e-30]\ntd = [0, 10]\n",
            "lies outside [ranges]",
        ),
        (
            "[baseline]\nkp = 4.56\nti = 8.85\ntd = 5.9\n[ranges]\nkp = [0, 10]\nti = [0, 15]\ntd = [0, 6]\n",
            "ranges.td",
        ),
        (
            "preset = \"model-free\"\n[agent]\nactor_lr = 1e38\n",
            "not finite",
        ),
        ("[supervisor]\nr_bmk = -1.0\n", "supervisor.r_bmk"),
    ];
    for (i, (text, says)) in cases.iter().enumerate() {
        let file = dir.path().join(format!("{i}.toml"));
        std::fs::write(&file, text).unwrap();
        let run = dir.path().join(format!("run-{i}"));
        let case = if says == &"ranges.td" { "1" } else { "2" };
        let file = file.to_str().unwrap();
        let run_dir = run.to_str().unwrap();
        let args = [
            "tune",
            "--config",
            file,
            "--case",
            case,
            "--episodes",
            "50",
            "--out",
            run_dir,
        ];
        assert_refused(&args, says);
        assert!(!run.join("summary.json").exists(), "{text}");
    }
    for (args, says) in [
        (
            &["tune", "--episodes", "18446744073709551615"][..],
            "key 'episodes'",
        ),
        (&["simulate", "--samples", "4294967295"][..], "loop.samples"),
        (&["simulate", "--r-bmk", "-1"][..], "supervisor.r_bmk"),
        (&["tune", "--plant-gain", "0"][..], "numerator is zero"),
    ] {
        assert_refused(args, says);
    }
}

#[test]
fn a_diverging_seed_is_named_and_ends_the_run() {
    // The actor's NaN panicked inside the --seeds worker threads; now the
    // run ends naming the lowest failing seed and the episode. (At 1e38
    // Adam's first step, lr/(1 − β₁), overflows f32; smaller rates the
    // layer norms keep finite, and the actor just saturates.)
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("nan.toml");
    std::fs::write(&file, "preset = \"model-free\"\n[agent]\nactor_lr = 1e38\n").unwrap();
    let out = dir.path().join("seeds");
    let args = [
        "tune",
        "--config",
        file.to_str().unwrap(),
        "--seeds",
        "1..3",
        "--episodes",
        "50",
        "--out",
        out.to_str().unwrap(),
    ];
    assert_refused(&args, "seed 1: episode 1: the actor's output is not finite");
    assert!(!out.join("summary.json").exists());
}
