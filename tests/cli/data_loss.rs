//! Nothing a user has is lost: `--replace` empties only what a run wrote,
//! an output is never an input, an interrupted or damaged run is never
//! silently thrown away, a run refused at its start leaves nothing, and
//! outputs are checked before the work (the data-loss items of the
//! adversarial round).

use super::{arg, assert_refused, pidtune, short_tune};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Every file under `dir` with its bytes, for "nothing changed".
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let bytes = std::fs::read(&p).unwrap();
                files.push((p, bytes));
            }
        }
    }
    files.sort();
    files
}

#[test]
fn replace_refuses_a_directory_that_holds_anything_a_run_did_not_write() {
    let dir = tempfile::tempdir().unwrap();
    let checkout = dir.path().join("checkout");
    std::fs::create_dir_all(checkout.join(".git/refs")).unwrap();
    std::fs::write(checkout.join(".git/HEAD"), "ref: refs/heads/main\n").unwrap();
    std::fs::write(checkout.join("README.md"), "# mine\n").unwrap();
    // Even with a file that a run would write.
    std::fs::write(checkout.join("summary.json"), "{}").unwrap();
    let before = snapshot(&checkout);
    for extra in [&["--replace"][..], &[]] {
        let args = [
            &["tune", "--episodes", "3", "--out", arg(&checkout)][..],
            extra,
        ]
        .concat();
        assert_refused(&args, "which pidtune did not write");
    }
    assert_eq!(snapshot(&checkout), before, "nothing removed or changed");
    // The same for compare.
    assert_refused(
        &[
            "compare",
            "--tuners",
            "safe-bo",
            "--seeds",
            "1..1",
            "--episodes",
            "3",
            "--out",
            arg(&checkout),
            "--replace",
        ],
        "which pidtune did not write",
    );
    assert_eq!(snapshot(&checkout), before);
    // A run's own directory is emptied and reused.
    let run = dir.path().join("run");
    let tune = |extra: &[&str]| pidtune(&short_tune(&run, extra));
    assert!(tune(&[]).status.success());
    assert_refused(&short_tune(&run, &[]), "earlier run");
    let again = tune(&["--replace"]);
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
}

#[test]
fn an_output_is_never_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let record = dir.path().join("rec.csv");
    let out = pidtune(&["simulate", "--record", arg(&record)]);
    assert!(out.status.success());
    let record_bytes = std::fs::read(&record).unwrap();
    assert_refused(
        &["identify", arg(&record), "--out", arg(&record), "--replace"],
        "is the input the record",
    );
    let spelled = dir.path().join(".").join("rec.csv");
    assert_refused(
        &["identify", arg(&record), "--plot", arg(&spelled)],
        "is the input the record",
    );
    assert_eq!(std::fs::read(&record).unwrap(), record_bytes);
    let loop_file = dir.path().join("rec.loop.toml");
    assert!(pidtune(&["identify", arg(&record)]).status.success());
    let loop_bytes = std::fs::read(&loop_file).unwrap();
    assert_refused(
        &["identify", arg(&record), "--out", arg(&loop_file)],
        "exists",
    );
    for flag in ["--record", "--plot"] {
        assert_refused(
            &[
                "simulate",
                "--config",
                arg(&loop_file),
                flag,
                arg(&loop_file),
            ],
            "is the input --config",
        );
    }
    assert_refused(
        &["simulate", "--record", arg(&record), "--plot", arg(&record)],
        "is also --record",
    );
    assert_eq!(std::fs::read(&loop_file).unwrap(), loop_bytes);
    assert_eq!(std::fs::read(&record).unwrap(), record_bytes);
    // --replace overwrites a loop file it is asked to.
    let replaced = pidtune(&[
        "identify",
        arg(&record),
        "--out",
        arg(&loop_file),
        "--replace",
    ]);
    assert!(replaced.status.success());
}

#[test]
fn outputs_are_checked_before_the_work_starts() {
    let dir = tempfile::tempdir().unwrap();
    let record = dir.path().join("rec.csv");
    assert!(
        pidtune(&["simulate", "--record", arg(&record)])
            .status
            .success()
    );
    let missing = dir.path().join("nowhere").join("x.png");
    assert_refused(
        &["identify", arg(&record), "--plot", arg(&missing)],
        "nowhere",
    );
    assert!(
        !dir.path().join("rec.loop.toml").exists(),
        "no loop file written"
    );
    // A record into a directory: refused before any figure is drawn.
    let plot = dir.path().join("p.png");
    assert_refused(
        &[
            "simulate",
            "--record",
            arg(dir.path()),
            "--plot",
            arg(&plot),
        ],
        "is a directory",
    );
    assert!(!plot.exists());
    assert!(!dir.path().join("p-frequency.png").exists());
    // The batch commands refuse a report they could not write at once.
    let started = Instant::now();
    let suite_out = dir.path().join("suite");
    assert_refused(
        &["suite", "--out", arg(&suite_out), "--report", arg(&missing)],
        "nowhere",
    );
    assert!(!suite_out.exists());
    let under_file = record.join("REPRODUCTION.md");
    let results = dir.path().join("results");
    assert_refused(
        &[
            "reproduce",
            "--out",
            arg(&results),
            "--report",
            arg(&under_file),
        ],
        "is not a directory",
    );
    assert!(!results.exists());
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "refused before the batch ran"
    );
}

#[test]
fn a_device_run_refused_at_its_start_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("board");
    let tune = |link: &str| pidtune(&short_tune(&out, &["--loop", link]));
    // A missing image is a wrong argument (2); a device that cannot be
    // reached is the link's failure (3), with nothing to resume.
    for (link, code) in [
        ("qemu:/nonexistent/firmware", 2),
        ("serial:/dev/null", 3),
        ("tcp:no-such-host.invalid:9", 3),
    ] {
        let refused = tune(link);
        assert_eq!(refused.status.code(), Some(code), "{link}");
        assert!(
            !String::from_utf8_lossy(&refused.stderr).contains("--resume"),
            "{link}: nothing to resume"
        );
        assert!(
            !out.exists(),
            "{link}: {:?}",
            std::fs::read_dir(&out).map(|d| d.count())
        );
    }
    // A directory that was there stays, and takes the next run.
    std::fs::create_dir(&out).unwrap();
    assert_eq!(tune("serial:/dev/null").status.code(), Some(3));
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
    // A loop only the simulator runs is refused before anything is written.
    let noisy = dir.path().join("noisy.toml");
    std::fs::write(
        &noisy,
        "[plant]\nkind = \"fopdt\"\ngain = 2.0\ntime_constant = 10.0\ndead_time = 3.0\n\n[loop]\nsample_time = 0.5\nsetpoint = 50.0\nu_limits = [0.0, 100.0]\nnoise_std = 0.01\n",
    )
    .unwrap();
    assert_refused(
        &[
            "tune",
            "--config",
            arg(&noisy),
            "--loop",
            "tcp:127.0.0.1:9",
            "--out",
            arg(&out),
        ],
        "noise_std",
    );
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
    let ran = pidtune(&short_tune(&out, &[]));
    assert!(
        ran.status.success(),
        "{}",
        String::from_utf8_lossy(&ran.stderr)
    );
}

/// Starts `tune ARGS` and kills it (`kill -9`) once `journal` holds more
/// than `bytes`.
pub(super) fn kill_when_journaled(args: &[&str], journal: &Path, bytes: u64) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("pidtune starts");
    let deadline = Instant::now() + Duration::from_secs(120);
    while std::fs::metadata(journal).map_or(0, |m| m.len()) <= bytes {
        assert!(Instant::now() < deadline, "nothing journaled in 120 s");
        assert!(
            child.try_wait().unwrap().is_none(),
            "it ended before the kill"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
}

/// `summary.json` without its wall times.
fn summary_without_times(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                for key in ["wall_s", "tuner_ms", "pretraining"] {
                    m.remove(key);
                }
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

const SEEDS_RUN: [&str; 7] = [
    "--preset",
    "model-free",
    "--episodes",
    "600",
    "--seeds",
    "1..2",
    "--out",
];

#[test]
fn an_interrupted_multi_seed_run_resumes_to_the_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let run = pidtune(&[&["tune"][..], &SEEDS_RUN, &[arg(&whole)]].concat());
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let cut = dir.path().join("cut");
    kill_when_journaled(
        &[&["tune"][..], &SEEDS_RUN, &[arg(&cut)]].concat(),
        &cut.join("seed-1/episodes.journal"),
        1 << 16,
    );
    assert!(!cut.join("summary.json").exists());
    assert_refused(
        &["tune", "--preset", "model-free", "--out", arg(&cut)],
        "earlier run",
    );
    // One seed alone, then the whole: each continues what it had.
    let one = pidtune(&["tune", "--resume", arg(&cut.join("seed-1")), "--json"]);
    assert!(
        one.status.success(),
        "{}",
        String::from_utf8_lossy(&one.stderr)
    );
    let resumed = pidtune(&["tune", "--resume", arg(&cut)]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    assert_eq!(summary_without_times(&cut), summary_without_times(&whole));
    for seed in ["seed-1", "seed-2"] {
        assert_eq!(
            std::fs::read(cut.join(seed).join("episodes.csv")).unwrap(),
            std::fs::read(whole.join(seed).join("episodes.csv")).unwrap(),
            "{seed}"
        );
        assert!(!cut.join(seed).join("episodes.journal").exists());
    }
    assert_refused(&["tune", "--resume", arg(&cut)], "has finished");
}

#[test]
fn a_damaged_journal_record_is_named_and_cut_only_on_request() {
    let dir = tempfile::tempdir().unwrap();
    let args = |out: &Path| {
        vec![
            "tune".to_string(),
            "--preset".into(),
            "model-free".into(),
            "--episodes".into(),
            "600".into(),
            "--out".into(),
            arg(out).into(),
        ]
    };
    let whole = dir.path().join("whole");
    let whole_args = args(&whole);
    let run = pidtune(&whole_args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(run.status.success());
    let cut = dir.path().join("cut");
    let cut_args = args(&cut);
    let journal = cut.join("episodes.journal");
    kill_when_journaled(
        &cut_args.iter().map(String::as_str).collect::<Vec<_>>(),
        &journal,
        1 << 17,
    );
    // One flipped byte inside the journal's third record.
    let mut bytes = std::fs::read(&journal).unwrap();
    let first = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
    let second = u32::from_le_bytes(bytes[16 + first..20 + first].try_into().unwrap()) as usize;
    let third = 8 + (8 + first) + (8 + second);
    bytes[third + 30] ^= 0x01;
    std::fs::write(&journal, &bytes).unwrap();
    let out = pidtune(&["tune", "--resume", arg(&cut)]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("record 3 (episode 2) is damaged")
            && stderr.contains("valid records follow"),
        "{stderr}"
    );
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert_eq!(std::fs::read(&journal).unwrap(), bytes, "nothing changed");
    let resumed = pidtune(&["tune", "--resume", arg(&cut), "--cut-damaged"]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    assert_eq!(
        std::fs::read(cut.join("episodes.csv")).unwrap(),
        std::fs::read(whole.join("episodes.csv")).unwrap()
    );
}

#[test]
fn no_command_overwrites_a_file_it_did_not_write() {
    // `tradeoff --out d` replaced d/tradeoff.json that the user had put
    // there; so did map, suite and reproduce (which only locked their
    // directory) and simulate's --record and --plot.
    let dir = tempfile::tempdir().unwrap();
    let mine = |p: &Path| {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, b"mine\n").unwrap();
        p.to_path_buf()
    };
    let (map, tradeoff, suite, results) = (
        dir.path().join("map"),
        dir.path().join("tradeoff"),
        dir.path().join("suite"),
        dir.path().join("results"),
    );
    let notes = mine(&dir.path().join("notes.md"));
    let record = mine(&dir.path().join("rec.csv"));
    let cases: Vec<(Vec<&str>, PathBuf)> = vec![
        (vec!["map", "--out", arg(&map)], mine(&map.join("map.json"))),
        (
            vec!["tradeoff", "--out", arg(&tradeoff)],
            mine(&tradeoff.join("tradeoff.png")),
        ),
        (
            vec!["suite", "--out", arg(&suite)],
            mine(&suite.join("suite.json")),
        ),
        (
            vec!["suite", "--out", arg(&suite), "--report", arg(&notes)],
            notes.clone(),
        ),
        (
            vec!["reproduce", "--out", arg(&results)],
            mine(&results.join("case2").join("last_episodes.png")),
        ),
        (vec!["simulate", "--record", arg(&record)], record.clone()),
        (vec!["simulate", "--plot", arg(&notes)], notes.clone()),
    ];
    let started = Instant::now();
    for (args, file) in &cases {
        assert_refused(args, "pidtune did not write it");
        assert_eq!(std::fs::read(file).unwrap(), b"mine\n", "{args:?}");
    }
    assert!(
        started.elapsed() < Duration::from_secs(10),
        "refused before any work"
    );
    // A file pidtune wrote is replaced on a rerun; once changed by hand,
    // it is the user's.
    let sim = dir.path().join("sim.csv");
    for _ in 0..2 {
        assert!(
            pidtune(&["simulate", "--record", arg(&sim)])
                .status
                .success()
        );
    }
    std::fs::write(&sim, b"edited\n").unwrap();
    assert_refused(&["simulate", "--record", arg(&sim)], "changed since");
    assert_eq!(std::fs::read(&sim).unwrap(), b"edited\n");
    // identify --replace replaces its own loop file, not the user's.
    let fitted = dir.path().join("fitted.csv");
    assert!(
        pidtune(&["simulate", "--record", arg(&fitted)])
            .status
            .success()
    );
    let loop_file = mine(&dir.path().join("loop.toml"));
    assert_refused(
        &[
            "identify",
            arg(&fitted),
            "--out",
            arg(&loop_file),
            "--replace",
        ],
        "pidtune did not write it",
    );
    assert_eq!(std::fs::read(&loop_file).unwrap(), b"mine\n");
}
