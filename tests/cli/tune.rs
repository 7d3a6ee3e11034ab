//! `pidtune tune`: runs, their tables and summaries, the shield, the
//! tuners, and what a run refuses before it starts.

use super::{assert_refused, example, is_png, json, pidtune};
use serde_json::Value;
use std::process::Command;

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

#[test]
fn an_effort_or_tuned_form_is_refused_on_a_device_before_connecting() {
    // A device's episode does not measure the model's noise amplification,
    // and it never runs a form chosen after the run: the run is refused
    // before it connects (nothing listens on port 1) and writes nothing.
    // (A load step it applies: tests/device_loop.rs.)
    let dir = tempfile::tempdir().unwrap();
    let fopdt = std::fs::read_to_string(example("fopdt")).unwrap();
    for (key, table, says) in [
        (
            "effort",
            "[objective]\neffort = 1.0",
            "[objective] effort adds the gains' noise amplification",
        ),
        (
            "form",
            "[controller]\nderivative_filter = \"tuned\"",
            "[controller] \"tuned\" chooses the form on the model after the run",
        ),
    ] {
        let config = dir.path().join(format!("{key}.toml"));
        std::fs::write(&config, format!("{fopdt}\n{table}\n")).unwrap();
        let out = dir.path().join(key);
        assert_refused(
            &[
                "tune",
                "--config",
                config.to_str().unwrap(),
                "--loop",
                "tcp:127.0.0.1:1",
                "--out",
                out.to_str().unwrap(),
            ],
            says,
        );
        assert!(!out.join("summary.json").exists());
    }
}

#[test]
fn a_load_weighted_runs_table_states_the_step_episode_firmware_watches() {
    // Firmware applies no load step and weighs no error: the table of a
    // loop trained on the weighted step-and-load episode must state the
    // setpoint step alone — its T, and an R_bmk on its unweighted scale —
    // or a firmware supervisor would compare an unweighted running reward
    // over T samples with a benchmark for 2T weighted ones.
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("load.toml");
    let fopdt = std::fs::read_to_string(example("fopdt")).unwrap();
    std::fs::write(&config, format!("{fopdt}\n[objective]\nload = 3.0\n")).unwrap();
    let out = dir.path().join("run");
    let summary = safe_bo_json(&config, "5", &out);
    assert_eq!(summary["exported"], true, "{summary}");
    let objective = &summary["loop"]["objective"];
    let step_samples = objective["step_samples"].as_u64().unwrap();
    let bytes = std::fs::read(out.join("gains.bin")).unwrap();
    let view = pid_core::GainTableView::new(&bytes).unwrap();
    let stated = view.supervisor();
    assert_eq!(u64::from(stated.episode_len), step_samples);
    // The baseline's weighted episode costs ½(MSE_step + 3·MSE_step) by the
    // objective's normalisation: 2 MSE_step, so the step's R_bmk is half
    // the training episode's.
    let trained = summary["r_bmk"].as_f64().unwrap();
    let ratio = f64::from(stated.benchmark_mse) / trained;
    assert!((ratio - 0.5).abs() < 1e-4, "{ratio}");
    assert_eq!(
        summary["table"]["r_bmk"].as_f64().unwrap() as f32,
        stated.benchmark_mse
    );
    assert!(
        summary["table"]["chose"]
            .as_str()
            .unwrap()
            .contains("the setpoint step alone"),
        "{summary}"
    );
    // The firmware's own reader builds a supervisor from it.
    supervisor_core::SupervisorConfig::from_table(&view).unwrap();
}

#[test]
fn a_tuned_controller_form_is_chosen_for_the_final_gains_and_exported() {
    // `[controller] … = "tuned"`: the run's episodes run b = 1 and no
    // filter; the form is then chosen for the final gains, and the summary,
    // the table and its controller block are of the loop with it.
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("tuned.toml");
    let fopdt = std::fs::read_to_string(example("fopdt")).unwrap();
    std::fs::write(
        &config,
        format!(
            "{fopdt}\n[objective]\nload = 3.0\neffort = 0.2\n\n[controller]\nsetpoint_weight = \"tuned\"\nderivative_filter = \"tuned\"\n"
        ),
    )
    .unwrap();
    let out = dir.path().join("run");
    let summary = safe_bo_json(&config, "12", &out);
    assert_eq!(summary["exported"], true, "{summary}");
    let form = &summary["controller_form"];
    let chosen = |k: &str| form["settings"][k].as_f64().unwrap() as f32;
    assert!(form["chose"].as_str().unwrap().starts_with("controller: "));
    assert!(form["cost"].as_f64().unwrap() <= form["cost_tuned_with"].as_f64().unwrap());
    // The summary's final cost is the chosen form's.
    let final_mse = summary["final"]["mse"].as_f64().unwrap();
    assert!((final_mse / form["cost"].as_f64().unwrap() - 1.0).abs() < 1e-5);
    let bytes = std::fs::read(out.join("gains.bin")).unwrap();
    let view = pid_core::GainTableView::new(&bytes).unwrap();
    let stated = view.controller();
    assert_eq!(
        (stated.setpoint_weight, stated.derivative_filter),
        (chosen("setpoint_weight"), chosen("derivative_filter"))
    );
}

/// `tune --config CONFIG --preset safe-bo --episodes N --json --out OUT`.
fn safe_bo_json(config: &std::path::Path, episodes: &str, out: &std::path::Path) -> Value {
    json(&[
        "tune",
        "--config",
        config.to_str().unwrap(),
        "--preset",
        "safe-bo",
        "--episodes",
        episodes,
        "--json",
        "--out",
        out.to_str().unwrap(),
    ])
}
