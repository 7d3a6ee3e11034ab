//! The adversarial round of "Consistent, honest outputs…" beyond its
//! data-loss items: each case ends with exit 2 and one line, fast.

use super::assert_refused;
use std::time::{Duration, Instant};

#[test]
fn a_tiny_map_step_is_refused_before_the_grid_is_built() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("map");
    for step in ["1e-5", "1e-9", "1e-30"] {
        let started = Instant::now();
        assert_refused(
            &[
                "map",
                "--case",
                "2",
                "--step",
                step,
                "--out",
                out.to_str().unwrap(),
            ],
            "grid points, more than the 2000000 a map runs",
        );
        assert!(started.elapsed() < Duration::from_secs(5), "{step}");
    }
}

#[test]
fn denominators_whose_poles_never_converged_end_in_one_line() {
    // `1/s³`, `2/s³`, `1/(s⁴ + 1)`, `1/(s⁶ + 1)`: every loop command hung
    // in the poles' unbounded eigenvalue iteration.
    let dir = tempfile::tempdir().unwrap();
    for den in [
        "[1.0, 0.0, 0.0, 0.0]",
        "[2.0, 0.0, 0.0, 0.0]",
        "[1.0, 0.0, 0.0, 0.0, 1.0]",
        "[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]",
    ] {
        let config = dir.path().join("tf.toml");
        std::fs::write(
            &config,
            format!(
                "[plant]\nkind = \"tf\"\nnum = [1.0]\nden = {den}\n\n\
                 [loop]\nsample_time = 0.1\nsetpoint = 1.0\nu_limits = [-10.0, 10.0]\n"
            ),
        )
        .unwrap();
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_pidtune"))
            .args(["simulate", "--config", config.to_str().unwrap()])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(60);
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if Instant::now() > deadline {
                child.kill().unwrap();
                panic!("{den}: no answer in 60 s");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut stderr = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
        assert_eq!(status.code(), Some(2), "{den}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{den}: {stderr}");
        assert!(stderr.contains("no stabilising PID"), "{den}: {stderr}");
    }
}

/// Item 15, and `rules`' stability column: a rule that gives no gains for
/// the plant is reported with its reason while the others are scored, and
/// a rule whose loop is unstable says so and shows no margins.
#[test]
fn rules_report_each_rule_stable_unstable_or_inapplicable() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sopdt55.toml");
    std::fs::write(
        &file,
        "[plant]\nkind = \"sopdt\"\ngain = 1.0\ntime_constants = [5.0, 5.0]\n\
         [loop]\nsample_time = 0.1\nsetpoint = 1.0\nu_limits = [-5.0, 5.0]\n",
    )
    .unwrap();
    let config = file.to_str().unwrap();
    let out = super::pidtune(&["rules", "--config", config]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let line = |name: &str| {
        text.lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("no {name} in\n{text}"))
            .to_string()
    };
    assert!(line("closed_loop_specified").contains("no gains for this plant"));
    assert!(line("ziegler_nichols").contains("NO  unstable on the model: no margins"));
    assert!(line("amigo").contains(" yes  GM"));
    let json = super::json(&["rules", "--config", config, "--json"]);
    assert_eq!(json["ziegler_nichols"]["stable"], false);
    assert!(json["ziegler_nichols"].get("margins").is_none());
    assert_eq!(json["amigo"]["stable"], true);
    assert!(json["simc"]["error"].as_str().unwrap().contains("Kp"));
    assert!(
        json["amigo"].get("robust").is_none(),
        "no set, no worst case"
    );
}

/// Item 8: a step the actuator cannot hold at rest is refused by `tune`
/// before any episode — `−1/(s + 1)` with `u ∈ [0, 100]` and `r = 50`
/// needs `u = −50`; the paper's plant at `r = −7.5` needs `u = −25`,
/// beyond Case 2's −20 — while `simulate` still shows what it does.
#[test]
fn a_setpoint_the_actuator_cannot_hold_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("negative.toml");
    std::fs::write(
        &file,
        "[plant]\nkind = \"fopdt\"\ngain = -1.0\ntime_constant = 1.0\n\
         [loop]\nsample_time = 0.1\nsetpoint = 50.0\nu_limits = [0.0, 100.0]\n",
    )
    .unwrap();
    let out = dir.path().join("run");
    let config = file.to_str().unwrap();
    assert_refused(
        &["tune", "--config", config, "--out", out.to_str().unwrap()],
        "needs u = r/G(0) = -50 (r = 50, G(0) = -1), outside loop.u_limits [0, 100]",
    );
    assert!(!out.exists(), "nothing written");
    assert!(
        super::pidtune(&["simulate", "--config", config])
            .status
            .success()
    );
    let paper = dir.path().join("paper.toml");
    std::fs::write(&paper, "[loop]\nsetpoint = -7.5\n").unwrap();
    let paper = paper.to_str().unwrap();
    assert_refused(
        &[
            "tune",
            "--config",
            paper,
            "--case",
            "2",
            "--out",
            out.to_str().unwrap(),
        ],
        "u = r/G(0) = -25",
    );
    assert!(!out.exists(), "nothing written");
}

/// Item 11: a table is checked against the plant it is exported for, not
/// only the loop's settings: the paper's gains tuned at K = 0.3 are refused
/// at K = 0.9, where they are unstable.
#[test]
fn export_refuses_a_table_unstable_on_the_loops_plant() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let tuned = super::json(&[
        "tune",
        "--episodes",
        "100",
        "--seed",
        "2",
        "--out",
        run.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(tuned["exported"], true);
    let table = run.join("gains.bin");
    let table = table.to_str().unwrap();
    let at = |gain: &str| {
        super::pidtune(&[
            "export",
            "--table",
            table,
            "--format",
            "c",
            "--plant-gain",
            gain,
        ])
    };
    assert!(at("0.3").status.success());
    let out = at("0.9");
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("is unstable on this loop's plant (spectral radius 1.0"),
        "{stderr}"
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn identify_never_writes_a_loop_file_the_other_commands_refuse() {
    // Each of these wrote a loop file (one with `NaN`, not TOML) that
    // every other command then refused.
    let dir = tempfile::tempdir().unwrap();
    let record = dir.path().join("rec.csv");
    assert!(
        super::pidtune(&["simulate", "--record", record.to_str().unwrap()])
            .status
            .success()
    );
    let out = dir.path().join("rec.loop.toml");
    let identify = |flags: &[&str]| {
        let mut args = vec![
            "identify",
            record.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(flags);
        args.into_iter().map(str::to_owned).collect::<Vec<_>>()
    };
    for (flags, says) in [
        (
            &["--samples", "5"][..],
            "--samples 5 must lie in 10..=10000000",
        ),
        (&["--samples", "4294967295"], "must lie in 10..=10000000"),
        (
            &["--setpoint", "1e300"],
            "--setpoint 1e300 must be a number within ±1e15",
        ),
        (
            &["--u-limits", "5,1"],
            "the lower limit must be below the upper",
        ),
        (
            &["--u-limits", "1,1"],
            "the lower limit must be below the upper",
        ),
        (
            &["--u-limits", "-1e300,1e300"],
            "--u-limits -1e300,1e300: each must be a number within",
        ),
        (
            &["--u-limits", "nan,1"],
            "--u-limits NaN,1: each must be a number",
        ),
    ] {
        let args = identify(flags);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_refused(&args, says);
        assert!(!out.exists(), "{flags:?}: nothing written");
    }
    // A record whose time step no f32 holds: the file it gives is read
    // back as the other commands read it, and refused.
    let tiny = dir.path().join("tiny.csv");
    let mut text = String::from("t,u,y\n");
    for k in 0..200 {
        let y = if k >= 10 {
            1.0 - (-f64::from(k - 10) / 20.0).exp()
        } else {
            0.0
        };
        text += &format!("{:e},{},{y}\n", f64::from(k) * 1e-300, u8::from(k >= 10));
    }
    std::fs::write(&tiny, text).unwrap();
    assert_refused(
        &[
            "identify",
            tiny.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        "the loop file it gives would be refused",
    );
    assert!(!out.exists());
    // What it writes, every other command reads.
    let args = identify(&["--setpoint", "2", "--u-limits", "-1e30,1e30"]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    assert!(super::pidtune(&args).status.success());
    assert!(
        super::pidtune(&["simulate", "--config", out.to_str().unwrap()])
            .status
            .success()
    );
}

#[test]
fn refusals_name_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let file = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path.to_str().unwrap().to_owned()
    };
    // A negative number is a value, refused as one ("unexpected argument
    // '-1' found" before).
    assert_refused(&["tune", "--seed", "-1"], "invalid value '-1' for '--seed");
    assert_refused(
        &["tune", "--link-timeout", "-1", "--loop", "tcp:127.0.0.1:9"],
        "--link-timeout -1: seconds, more than 0",
    );
    assert_refused(
        &[
            "tune",
            "--link-timeout",
            "1e308",
            "--loop",
            "tcp:127.0.0.1:9",
        ],
        "--link-timeout 1e308: seconds",
    );
    assert_refused(&["map", "--step", "-1"], "--step -1 must lie in");
    // Zero is not negative.
    let zero = file(
        "zero.toml",
        "[plant]\nkind = \"fopdt\"\ngain = 1.0\ntime_constant = 0\ndead_time = 1\n",
    );
    assert_refused(
        &["simulate", "--config", &zero],
        "time constant must be positive",
    );
    // A duplicate key: which, and where.
    let twice = file(
        "twice.toml",
        "[plant]\nkind = \"fopdt\"\ngain = 1.0\ngain = 2.0\n",
    );
    assert_refused(
        &["simulate", "--config", &twice],
        "line 4: duplicate key (at `gain`)",
    );
    // A tuner the preset does not run: the clash, not the episode bound
    // it then breaks.
    let clash = file("clash.toml", "preset = \"paper\"\ntuner = \"safe-bo\"\n");
    assert_refused(
        &["tune", "--config", &clash, "--episodes", "3"],
        "key 'tuner' = \"safe-bo\" clashes with preset \"paper\", whose tuner is ddpg",
    );
    // An unstable [baseline]: analysed, with the line tune refuses it by.
    let unstable = file(
        "unstable.toml",
        "[plant]\nkind = \"fopdt\"\ngain = 1.0\ntime_constant = 10.0\ndead_time = 1.0\n\n\
         [loop]\nsample_time = 0.1\nsetpoint = 1.0\nu_limits = [-50.0, 50.0]\n\n\
         [baseline]\nkp = 40.0\nti = 1.0\ntd = 0.0\n",
    );
    for command in ["simulate", "rules", "map"] {
        let mut args = vec![command, "--config", &unstable];
        let out_dir = dir.path().join(format!("{command}-out"));
        if command == "map" {
            args.extend(["--out", out_dir.to_str().unwrap()]);
        }
        let run = super::pidtune(&args);
        assert!(run.status.success(), "{command}");
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(
            stderr.contains("warning: the baseline [40, 1, 0] is unstable on the model")
                && stderr.contains("tune refuses this loop"),
            "{command}: {stderr}"
        );
    }
    assert_refused(
        &["tune", "--config", &unstable, "--episodes", "3"],
        "the baseline [40, 1, 0] is unstable",
    );
}

#[test]
fn the_largest_version_2_table_is_read() {
    // The size cap was version 1's length for 65 535 entries: valid
    // version 2 tables of more than 65 531 entries were refused unread.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run = super::pidtune(&super::short_tune(&out, &["--rule", "combined"]));
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let small = std::fs::read(out.join("gains.bin")).unwrap();
    assert_eq!(
        u16::from_le_bytes([small[4], small[5]]),
        2,
        "a version 2 table"
    );
    // Its header and rule block, then 65 535 entries of its first gains.
    let entries_at = 72 + pid_core::RULE_BLOCK_LEN;
    let entry = &small[entries_at + 4..entries_at + 16];
    let count = usize::from(u16::MAX);
    let mut big = small[..entries_at].to_vec();
    for k in 0..count {
        big.extend_from_slice(&(k as f32).to_le_bytes());
        big.extend_from_slice(entry);
    }
    let len = big.len() + 4;
    big[6..8].copy_from_slice(&u16::MAX.to_le_bytes());
    big[8..12].copy_from_slice(&(len as u32).to_le_bytes());
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&big);
    big.extend_from_slice(&crc.to_le_bytes());
    assert!(big.len() > pid_core::encoded_len(count).unwrap());
    let path = dir.path().join("big.bin");
    std::fs::write(&path, &big).unwrap();
    let inspect = super::pidtune(&["inspect", path.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(
        inspect.status.success() && text.contains("gain table v2"),
        "{text}{}",
        String::from_utf8_lossy(&inspect.stderr)
    );
    // One byte more is past every version's largest table.
    std::fs::write(&path, [big.as_slice(), &[0; 65]].concat()).unwrap();
    assert_refused(&["inspect", path.to_str().unwrap()], "larger than");
}

#[test]
fn a_run_of_minutes_beyond_its_bound_is_refused_up_front() {
    // Each of these was accepted and then ran for minutes without a word.
    let dir = tempfile::tempdir().unwrap();
    let long = dir.path().join("long.toml");
    std::fs::write(
        &long,
        "[plant]\nkind = \"fopdt\"\ngain = 2.0\ntime_constant = 10.0\ndead_time = 3.0\n\n\
         [loop]\nsample_time = 0.5\nsetpoint = 1.0\nu_limits = [-50.0, 50.0]\nsamples = 1000000\n",
    )
    .unwrap();
    let pretrain = dir.path().join("pretrain.toml");
    std::fs::write(&pretrain, "[agent]\npretrain_episodes = 10000000\n").unwrap();
    let record = dir.path().join("long.csv");
    let mut text = String::from("t,u,y\n");
    for k in 0..100_001u32 {
        text += &format!(
            "{},{},{}\n",
            f64::from(k) * 0.01,
            u8::from(k >= 100),
            f64::from(k) * 1e-3
        );
    }
    std::fs::write(&record, text).unwrap();
    let out = dir.path().join("out");
    let (long, pretrain, record, out) = (
        long.to_str().unwrap(),
        pretrain.to_str().unwrap(),
        record.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let started = Instant::now();
    for (args, says) in [
        (
            &["tune", "--config", long, "--episodes", "1", "--out", out][..],
            "× 1000000 samples = 6.9e10 steps, more than the 2e10 a run takes",
        ),
        (
            &["map", "--config", long, "--out", out],
            "more than the 2e10 a map runs",
        ),
        (
            &[
                "tune",
                "--config",
                pretrain,
                "--episodes",
                "3",
                "--out",
                out,
            ],
            "agent.pretrain_episodes' must lie in 0..=1000000",
        ),
        (
            &["tune", "--episodes", "2000000", "--out", out],
            "must lie in 1..=1000000",
        ),
        (
            &["reproduce", "--episodes", "10000001", "--out", out],
            "--episodes must lie in 8..=100000",
        ),
        (
            &["identify", record, "--out", out],
            "100001 rows, more than the 100000 identify fits",
        ),
    ] {
        assert_refused(args, says);
    }
    assert!(started.elapsed() < Duration::from_secs(20));
    assert!(!std::path::Path::new(out).exists(), "nothing written");
}

#[test]
fn identify_refuses_noise_and_an_output_ahead_of_its_input() {
    use rand::SeedableRng as _;
    use rand_distr::Distribution as _;
    // Pure noise fitted at NRMSE 0.99 and an output moving before its
    // input at 0.18: both were written, and tune exported tables from them.
    let dir = tempfile::tempdir().unwrap();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(4);
    let noise = rand_distr::Normal::new(0.0, 1.0).unwrap();
    let write = |name: &str, rows: &mut dyn Iterator<Item = (f64, f64, f64)>| {
        let path = dir.path().join(name);
        let text: String = std::iter::once("t,u,y\n".to_owned())
            .chain(rows.map(|(t, u, y)| format!("{t},{u},{y}\n")))
            .collect();
        std::fs::write(&path, text).unwrap();
        path.to_str().unwrap().to_owned()
    };
    let samples: Vec<f64> = (0..400).map(|_| noise.sample(&mut rng)).collect();
    let held = write(
        "noise-held.csv",
        &mut (0..400).map(|k| (f64::from(k) * 0.5, 1.0, samples[k as usize])),
    );
    let stepped = write(
        "noise-step.csv",
        &mut (0..400).map(|k| {
            (
                f64::from(k) * 0.5,
                f64::from(u8::from(k >= 20)),
                samples[k as usize],
            )
        }),
    );
    let response = |k: i32| {
        if k >= 10 {
            1.0 - (-f64::from(k - 10) / 30.0).exp()
        } else {
            0.0
        }
    };
    let ahead = write(
        "ahead.csv",
        &mut (0..400).map(|k| {
            (
                f64::from(k) * 0.5,
                f64::from(u8::from(k >= 60)),
                response(k),
            )
        }),
    );
    let out = dir.path().join("out.toml");
    let out = out.to_str().unwrap();
    for (record, says) in [
        (&held, "the best fit leaves NRMSE 0.9"),
        (&stepped, "y moves before u does"),
        (&ahead, "y moves before u does — by 80 %"),
    ] {
        assert_refused(&["identify", record, "--out", out], says);
        assert!(!std::path::Path::new(out).exists());
    }
    // The same response with the input's step where it belongs is fitted.
    let causal = write(
        "causal.csv",
        &mut (0..400).map(|k| {
            (
                f64::from(k) * 0.5,
                f64::from(u8::from(k >= 10)),
                response(k),
            )
        }),
    );
    assert!(
        super::pidtune(&["identify", &causal, "--out", out])
            .status
            .success()
    );
}
