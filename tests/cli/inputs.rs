//! Arguments, inputs and outputs every command shares: one-line refusals,
//! files that are not regular, a full stdout or disk, absurd sizes.

use super::{assert_refused, is_png, pidtune};
use std::path::Path;
use std::process::Command;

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
fn an_output_into_a_missing_directory_is_named_plainly() {
    // The figure backend's refusal was a debug dump of an `ImageError`.
    assert_refused(
        &["simulate", "--plot", "/nonexistent/dir/episode.png"],
        "error: --plot /nonexistent/dir/episode.png: its directory /nonexistent/dir: No such file or directory",
    );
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
                !name.starts_with('.') || name == ".pidtune-lock" || name == trainer::fs::RECORD,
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
