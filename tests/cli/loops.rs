//! Any plant from one loop file: every command runs it, and loops the
//! tool cannot run are refused in one line.

use super::{EXAMPLE_LOOPS, example, json, pidtune};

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
