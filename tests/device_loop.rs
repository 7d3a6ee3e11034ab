//! Tuning a live loop (docs/WIRE.md): `pidtune tune --loop …` against the
//! Cortex-M4 episode server (`tests/firmware/src/bin/episode-server.rs`) on
//! QEMU's mps2-an386, its UART0 on a TCP socket.
//!
//! - A run on the emulated board is the simulated run, file for file.
//! - Through a proxy that drops, corrupts, duplicates and delays bytes, with
//!   the board reset twice, the run still completes with the same episodes.
//! - A run killed with `kill -9` five times and resumed is the uninterrupted
//!   run.
//! - The board refuses every kind of malformed frame with its reason code.
//! - Without QEMU, the episode server built for the host: a run whose link
//!   dies resumes on another board to the uninterrupted run; a serial port
//!   (a pseudo-terminal pair) carries the same run.
//!
//! The QEMU tests are skipped, loudly, only when `qemu-system-arm` is absent;
//! CI installs it.

use link_core::{FrameReader, MAX_FRAME, Reason, Request, Response, RunEpisode, decode, encode};
use pid_core::{GainTable, OutputLimits};
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

#[path = "support/firmware.rs"]
mod support;
use support::{build_firmware, firmware_dir, have_qemu};

/// The episode-server images: the plain one, and one with link-core's
/// optional messages (features `experiments`, the commissioning
/// experiments, and `load-step`, the load step of protocol 5).
struct Images {
    plain: PathBuf,
    experiments: PathBuf,
}

/// Both images, built once, one after the other in the firmware's own
/// target directory (so the second reuses the first's dependencies); the
/// image with the options is copied aside before the plain one is built, so
/// the tests that run them at once are not raced. `None` without QEMU.
fn images() -> Option<&'static Images> {
    static IMAGES: OnceLock<Option<Images>> = OnceLock::new();
    IMAGES
        .get_or_init(|| {
            if !have_qemu() {
                eprintln!(
                    "\n!!! SKIPPED the device-loop test: qemu-system-arm is not installed !!!\n"
                );
                return None;
            }
            let built = firmware_dir().join("target/thumbv7em-none-eabihf/release/episode-server");
            let build = |features: &[&str]| {
                build_firmware(&[&["--bin", "episode-server"], features].concat());
            };
            build(&["--features", "experiments,load-step"]);
            let aside =
                Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/firmware-experiments");
            std::fs::create_dir_all(&aside).unwrap();
            let experiments = aside.join("episode-server");
            std::fs::copy(&built, &experiments).unwrap();
            build(&[]);
            Some(Images {
                plain: built,
                experiments,
            })
        })
        .as_ref()
}

/// The plain episode-server image; `None` without QEMU.
fn image() -> Option<&'static Path> {
    images().map(|i| i.plain.as_path())
}

fn pidtune(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(args)
        .output()
        .expect("pidtune runs");
    assert!(
        out.status.success(),
        "pidtune {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The stderr of a `pidtune` run that must fail.
fn refused_tune(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(args)
        .output()
        .expect("pidtune runs");
    assert!(!out.status.success(), "pidtune {args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `summary.json` without the wall times, which no two runs share.
fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    let object = value.as_object_mut().unwrap();
    object.remove("wall_s");
    object.remove("tuner_ms");
    // Where the figures come from differs by design: compared on its own.
    object.remove("basis");
    if let Some(p) = object
        .get_mut("pretraining")
        .and_then(|p| p.as_object_mut())
    {
        p.remove("wall_s");
    }
    value
}

fn assert_same_run(device: &Path, simulated: &Path) {
    let csv = |d: &Path| std::fs::read_to_string(d.join("episodes.csv")).unwrap();
    let (a, b) = (csv(device), csv(simulated));
    assert_eq!(a.lines().count(), b.lines().count(), "episode count");
    for (n, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        assert_eq!(
            x, y,
            "episodes.csv line {n}: device (left), simulator (right)"
        );
    }
    assert_eq!(summary(device), summary(simulated), "summary.json");
    assert!(
        !device.join("episodes.journal").exists(),
        "a finished run keeps no journal"
    );
}

fn simulated(dir: &Path, seed: &str, episodes: &str, extra: &[&str]) {
    let out = dir.to_str().unwrap();
    pidtune(
        &[
            &["tune", "--seed", seed, "--episodes", episodes, "--out", out],
            extra,
        ]
        .concat(),
    );
}

/// The final gains of a run's `summary.json`.
fn final_gains(summary: &serde_json::Value) -> pid_core::Gains {
    let g = |k: &str| summary["final"][k].as_f64().unwrap() as f32;
    pid_core::Gains::new(g("kp"), g("ti"), g("td")).unwrap()
}

fn link(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("link.json")).unwrap()).unwrap()
}

#[test]
fn a_run_on_the_emulated_board_is_the_simulated_run() {
    let Some(image) = image() else { return };
    let qemu = format!("qemu:{}", image.display());
    for tuner in [&[][..], &["--tuner", "safe-bo"][..]] {
        let base = tempfile::tempdir().unwrap();
        let (device, sim) = (base.path().join("device"), base.path().join("sim"));
        let out = device.to_str().unwrap();
        let args = [
            &[
                "tune",
                "--loop",
                &qemu,
                "--seed",
                "11",
                "--episodes",
                "50",
                "--out",
                out,
            ],
            tuner,
        ]
        .concat();
        let stdout = String::from_utf8(pidtune(&args).stdout).unwrap();
        simulated(&sim, "11", "50", tuner);
        assert_same_run(&device, &sim);
        // Each figure says whether the board measured it or the host's
        // model predicted it.
        let basis = |d: &Path| -> serde_json::Value {
            serde_json::from_str::<serde_json::Value>(
                &std::fs::read_to_string(d.join("summary.json")).unwrap(),
            )
            .unwrap()["basis"]
                .clone()
        };
        let (on_board, on_sim) = (basis(&device), basis(&sim));
        assert_eq!(on_board["same_plant"], false);
        assert!(
            on_board["plant"]
                .as_str()
                .unwrap()
                .starts_with("the device at qemu:"),
            "{on_board}"
        );
        assert_eq!(on_sim["same_plant"], true);
        for (key, expect) in [
            ("switches", "measured"),
            ("gap_to_optimum_pct", "predicted"),
        ] {
            assert!(
                on_board[expect]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|f| f == key),
                "{key} is {expect}: {on_board}"
            );
        }
        assert!(
            stdout.contains("measured: the episodes on the device at qemu:"),
            "{stdout}"
        );
        for line in stdout.lines().filter(|l| l.contains(" MSE ")) {
            assert!(
                line.starts_with("measured: ") || line.starts_with("predicted: "),
                "every line with a figure is labelled: {line}"
            );
        }
        let link = link(&device);
        assert_eq!(link["episodes"], 51, "the baseline's and 50 more");
        // The board announces itself at boot in protocol 1; the answer to the
        // host's hello is in the newest.
        assert_eq!(link["first_hello"]["protocol"], 6);
        assert_eq!(link["error"], serde_json::Value::Null);
    }
}

/// Eight safe-bo episodes of `config` (seeded `seed`) on the board at
/// `qemu` and in the simulator, into `dir/device` and `dir/local`: the same
/// run file for file, `gains.bin` included. The device run's directory and
/// stdout.
fn on_the_board_as_in_the_simulator(
    dir: &Path,
    config: &str,
    qemu: &str,
    seed: &str,
) -> (PathBuf, String) {
    let (device, local) = (dir.join("device"), dir.join("local"));
    let run = |out: &Path, link: &[&str]| {
        let args = [
            "tune",
            "--config",
            config,
            "--tuner",
            "safe-bo",
            "--seed",
            seed,
            "--episodes",
            "8",
            "--out",
            out.to_str().unwrap(),
        ];
        pidtune(&[&args[..], link].concat())
    };
    let stdout = String::from_utf8(run(&device, &["--loop", qemu]).stdout).unwrap();
    run(&local, &[]);
    assert_same_run(&device, &local);
    assert_eq!(
        std::fs::read(device.join("gains.bin")).unwrap(),
        std::fs::read(local.join("gains.bin")).unwrap()
    );
    (device, stdout)
}

/// The board's own loop is the paper's; a host's loop on the same plant
/// (another episode length, output limits and derived baseline) is
/// adopted over the link (protocol 3) without a new image, and runs as
/// the simulator runs it. One outside the board's envelope is refused,
/// naming the bound and the envelope.
#[test]
fn a_board_adopts_a_loop_inside_its_envelope_and_names_one_outside() {
    let Some(image) = image() else { return };
    let dir = tempfile::tempdir().unwrap();
    let qemu = format!("qemu:{}", image.display());
    let loop_file = |name: &str, limits: &str| {
        let path = dir.path().join(name);
        std::fs::write(
            &path,
            format!(
                "[plant]\nkind = \"sopdt\"\ngain = 0.3\ntime_constants = [5.0, 5.0]\ndead_time = 10.0\n\
                 [loop]\nsample_time = 1.0\nsamples = 150\nsetpoint = 7.5\nu_limits = {limits}\n"
            ),
        )
        .unwrap();
        path.to_str().unwrap().to_string()
    };
    let other = loop_file("other.toml", "[0.0, 80.0]");
    let (device, _) = on_the_board_as_in_the_simulator(dir.path(), &other, &qemu, "3");
    assert_eq!(link(&device)["adoptions"], 1);

    let wide = loop_file("wide.toml", "[-50.0, 100.0]");
    let out = dir.path().join("wide");
    let stderr = refused_tune(&[
        "tune",
        "--config",
        &wide,
        "--loop",
        &qemu,
        "--episodes",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        stderr.contains("does not adopt this run's loop: the run's output limits [-50, 100]")
            && stderr.contains("it takes Δt 1 s, outputs within [-20, 100], setpoints within [-100, 100], T ≤ 256 samples"),
        "{stderr}"
    );
    // The plain image has no experiments: commission says what to build.
    let refused = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(["commission", "--loop", &qemu, "--step", "10", "--out"])
        .arg(dir.path().join("board.toml"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        stderr.contains("does not run the commissioning experiments (build its image with link-core's `experiments` feature)"),
        "{stderr}"
    );
    assert!(!dir.path().join("board.toml").exists());
    let run = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(["tune", "--loop", "qemu:/no/such/image", "--episodes", "3"])
        .arg("--out")
        .arg(dir.path().join("other"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("no firmware image at /no/such/image"),
        "{stderr}"
    );
}

/// A loop with `[objective] load` on the board (protocol 5): each episode
/// the setpoint step, then the load step at the plant input, its errors
/// weighed in the board's running reward, as the simulator runs it — the
/// same episodes, summary and table. An image without link-core's
/// `load-step` refuses it before anything is tuned, naming the feature.
#[test]
fn a_load_weighted_loop_runs_on_the_board_as_in_the_simulator() {
    let Some(images) = images() else { return };
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("load.toml");
    std::fs::write(
        &config,
        "[plant]\nkind = \"sopdt\"\ngain = 0.3\ntime_constants = [5.0, 5.0]\ndead_time = 10.0\n\
         [loop]\nsample_time = 1.0\nsamples = 110\nsetpoint = 7.5\nu_limits = [0.0, 80.0]\n\
         [objective]\nload = 1.0\n",
    )
    .unwrap();
    let config = config.to_str().unwrap();
    let qemu = format!("qemu:{}", images.experiments.display());
    let (device, stdout) = on_the_board_as_in_the_simulator(dir.path(), config, &qemu, "4");
    assert!(
        stdout.contains("objective: setpoint 1 and load 1"),
        "{stdout}"
    );
    let s = summary(&device);
    assert_eq!(s["loop"]["objective"]["step_samples"], 110);
    let link = link(&device);
    assert_eq!(link["episodes"], 9);
    assert_eq!(link["last_hello"]["protocol"], 6);

    let plain = format!("qemu:{}", images.plain.display());
    let out = dir.path().join("plain");
    let stderr = refused_tune(&[
        "tune",
        "--config",
        config,
        "--loop",
        &plain,
        "--episodes",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        stderr.contains("it does not apply a load step ([objective] load; build its image with link-core's `load-step` feature)"),
        "{stderr}"
    );
    assert!(!dir.path().join("plain/summary.json").exists());
}

/// The episode-server image with the commissioning experiments and the
/// load step; `None` without QEMU.
fn experiments_image() -> Option<&'static Path> {
    images().map(|i| i.experiments.as_path())
}

/// From nothing but the board (its image built once, for its own loop):
/// `commission --relay` on the Cortex-M4 image under QEMU (the relay
/// alone: its hold at the bias is the bump identified, its `Ku` and `Pu`
/// are the board's within 5 % and hold the fits) writes a loop file of its
/// plant other than the paper's loop, which the board adopts; `tune` on it
/// ends with gains stable with `Ms ≤ 2.2` on the board's true plant (the
/// paper's, which the stand-in steps), near the constrained optimum, and
/// no episode switched.
#[test]
fn the_board_is_commissioned_from_nothing_and_tuned() {
    let Some(image) = experiments_image() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let qemu = format!("qemu:{}", image.display());
    let loop_file = dir.path().join("board.loop.toml");
    // The relay alone: its hold at its bias (12, a tenth of the board's
    // output range, from rest) is the bump identified, its ultimate point
    // the board's own, and the fits written predict it.
    let commissioned: serde_json::Value = serde_json::from_slice(
        &pidtune(&[
            "commission",
            "--loop",
            &qemu,
            "--setpoint",
            "5",
            "--relay",
            "--out",
            loop_file.to_str().unwrap(),
            "--json",
        ])
        .stdout,
    )
    .unwrap();
    let truth = sim::PlantModel::paper().discretize(1.0).unwrap();
    let closed_loop = sim::stability::ClosedLoop::new(&truth);
    let exact = closed_loop.margins(pid_core::Gains::new(1.0, 0.0, 0.0).unwrap());
    let measured = &commissioned["relay"]["measured"];
    let ku = measured["ku"].as_f64().unwrap();
    let pu = measured["pu"].as_f64().unwrap();
    let exact_pu = std::f64::consts::TAU / exact.phase_crossover.unwrap();
    assert!(
        (ku / exact.gain_margin.unwrap() - 1.0).abs() < 0.05,
        "{measured}"
    );
    assert!((pu / exact_pu - 1.0).abs() < 0.05, "{measured}");
    let choices = commissioned["identify"]["choices"].to_string();
    assert!(choices.contains("relay: Ku"), "{choices}");
    assert!(
        commissioned["identified_from"]
            .as_str()
            .unwrap()
            .contains("the relay's hold"),
        "{commissioned}"
    );
    assert_eq!(commissioned["relay"]["bias"], 12.0);
    assert!(dir.path().join("board.loop.relay.csv").exists());
    assert!(dir.path().join("board.loop.bump.csv").exists());
    let run = dir.path().join("run");
    pidtune(&[
        "tune",
        "--loop",
        &qemu,
        "--config",
        loop_file.to_str().unwrap(),
        "--tuner",
        "safe-bo",
        "--episodes",
        "15",
        "--seed",
        "1",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert_eq!(link(&run)["adoptions"], 1, "not the board's own loop");
    let s = summary(&run);
    assert_eq!(s["switches"], 0, "{s}");
    let gains = final_gains(&s);
    assert!(closed_loop.spectral_radius(gains) < 1.0, "{gains:?}");
    let ms = closed_loop.margins(gains).max_sensitivity;
    assert!(ms <= 2.2, "Ms {ms} on the board's plant");
    let gap = s["gap_to_optimum_pct"].as_f64().unwrap();
    assert!(gap <= 5.0, "{gap} % on the model");
    // Within 5 % of the board's own constrained optimum: the episode's MSE
    // on the board's plant (the paper's, as its stand-in process steps it)
    // under a law written here ([`errors_on`]), least over the loop's
    // ranges among gains stable with `Ms` within the run's bound on it.
    let y_rest = commissioned["identify"]["y_rest"].as_f64().unwrap();
    // The derived T (the loop file leaves it out), as the table states it.
    let samples = s["table"]["episode_len"].as_u64().unwrap() as usize;
    let limits = s["config"]["loop"]["u_limits"].as_array().unwrap();
    let limits = [limits[0].as_f64().unwrap(), limits[1].as_f64().unwrap()];
    let setpoint = s["config"]["loop"]["setpoint"].as_f64().unwrap();
    let mse = |g: pid_core::Gains| {
        let plant: sim::DiscretePlant<2, 16> = sim::PlantModel::paper()
            .discretize(1.0)
            .unwrap()
            .plant()
            .unwrap();
        let e = errors_on(
            &mut sim::StandIn(plant),
            g,
            (setpoint, limits),
            1.0,
            samples,
            (usize::MAX, 0.0),
            y_rest,
        );
        e.iter().map(|e| e * e).sum::<f64>() / samples as f64
    };
    let ranges: Vec<[f64; 2]> = s["loop"]["ranges"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| [r[0].as_f64().unwrap(), r[1].as_f64().unwrap()])
        .collect();
    let optimum = constrained_optimum(&ranges, s["max_ms"].as_f64().unwrap(), &closed_loop, mse);
    let (tuned, best) = (mse(gains), mse(optimum));
    eprintln!(
        "on the board: the final gains' MSE {tuned:.4}, its constrained optimum's {best:.4} \
         ({optimum:?}); the model's optimum {}",
        s["optimum"]["mse"]
    );
    assert!(tuned <= 1.05 * best, "{tuned} against {best}");
}

/// The emulated board, started by the test: UART0 and the QEMU monitor on
/// sockets the test accepted.
struct Board {
    qemu: Child,
    serial: TcpStream,
    monitor: TcpStream,
}

impl Board {
    fn start(image: &Path) -> Self {
        let serial = TcpListener::bind("127.0.0.1:0").unwrap();
        let monitor = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = |l: &TcpListener| l.local_addr().unwrap().port();
        let qemu = Command::new("qemu-system-arm")
            .args([
                "-cpu",
                "cortex-m4",
                "-machine",
                "mps2-an386",
                "-display",
                "none",
            ])
            .args(["-semihosting-config", "enable=on,target=native"])
            .arg("-serial")
            .arg(format!("tcp:127.0.0.1:{}", port(&serial)))
            .arg("-monitor")
            .arg(format!("tcp:127.0.0.1:{}", port(&monitor)))
            .arg("-kernel")
            .arg(image)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        let (serial, _) = serial.accept().unwrap();
        let (monitor, _) = monitor.accept().unwrap();
        serial.set_nodelay(true).unwrap();
        Self {
            qemu,
            serial,
            monitor,
        }
    }
}

impl Drop for Board {
    fn drop(&mut self) {
        let _ = self.qemu.kill();
        let _ = self.qemu.wait();
    }
}

/// A seeded xorshift stream: the proxy's fault schedule.
struct Faults(u64);

impl Faults {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
}

/// Copies `from` to `to`, one fault per `one_in` bytes on average: a
/// dropped, corrupted, duplicated or delayed byte. Device → host bytes
/// also trigger the board's resets at `resets` bytes forwarded.
fn forward(
    mut from: TcpStream,
    mut to: TcpStream,
    seed: u64,
    one_in: u64,
    mut resets: Vec<(u64, TcpStream)>,
    stop: Arc<AtomicBool>,
    faults: Arc<AtomicU64>,
) -> JoinHandle<()> {
    std::thread::spawn(move || {
        let mut rng = Faults(seed);
        let mut forwarded = 0u64;
        let mut buffer = [0u8; 1024];
        from.set_read_timeout(Some(Duration::from_millis(50)))
            .unwrap();
        while !stop.load(Ordering::Relaxed) {
            let n = match from.read(&mut buffer) {
                Ok(0) => return,
                Ok(n) => n,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    continue;
                }
                Err(_) => return,
            };
            let mut out = Vec::with_capacity(n + 4);
            for &byte in &buffer[..n] {
                forwarded += 1;
                if !rng.next().is_multiple_of(one_in) {
                    out.push(byte);
                    continue;
                }
                faults.fetch_add(1, Ordering::Relaxed);
                match rng.next() % 4 {
                    0 => {}
                    1 => out.push(byte ^ (1 + (rng.next() % 255) as u8)),
                    2 => out.extend([byte, byte]),
                    _ => {
                        if to.write_all(&out).is_err() {
                            return;
                        }
                        out.clear();
                        std::thread::sleep(Duration::from_millis(20));
                        out.push(byte);
                    }
                }
            }
            if to.write_all(&out).is_err() {
                return;
            }
            if let Some((at, _)) = resets.first()
                && forwarded >= *at
            {
                let (_, mut monitor) = resets.remove(0);
                monitor.write_all(b"system_reset\n").unwrap();
            }
        }
    })
}

#[test]
fn faults_on_the_link_and_two_resets_lose_no_episode() {
    let Some(image) = image() else { return };
    let board = Board::start(image);
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let address = format!("tcp:{}", listener.local_addr().unwrap());
    let base = tempfile::tempdir().unwrap();
    let (device, sim) = (base.path().join("device"), base.path().join("sim"));
    let out = device.to_str().unwrap().to_string();
    let run = std::thread::spawn(move || {
        pidtune(&[
            "tune",
            "--loop",
            &address,
            "--seed",
            "12",
            "--episodes",
            "50",
            "--link-timeout",
            "0.25",
            "--link-attempts",
            "60",
            "--out",
            &out,
        ])
    });
    let (host, _) = listener.accept().unwrap();
    host.set_nodelay(true).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let faults = Arc::new(AtomicU64::new(0));
    let monitor = || board.monitor.try_clone().unwrap();
    let up = forward(
        host.try_clone().unwrap(),
        board.serial.try_clone().unwrap(),
        0x9e37_79b9_7f4a_7c15,
        300,
        Vec::new(),
        Arc::clone(&stop),
        Arc::clone(&faults),
    );
    let down = forward(
        board.serial.try_clone().unwrap(),
        host,
        0xd1b5_4a32_d192_ed03,
        1200,
        vec![(25_000, monitor()), (60_000, monitor())],
        Arc::clone(&stop),
        Arc::clone(&faults),
    );
    run.join().expect("the run completes");
    stop.store(true, Ordering::Relaxed);
    let _ = (up.join(), down.join());
    simulated(&sim, "12", "50", &[]);
    assert_same_run(&device, &sim);
    let link = link(&device);
    let faults = faults.load(Ordering::Relaxed);
    eprintln!("{faults} faults injected; link: {link}");
    assert!(faults >= 51, "at least one fault per episode: {faults}");
    assert_eq!(link["episodes"], 51);
    assert_eq!(link["resets"], 2, "both resets seen: {link}");
    assert!(link["repeats"].as_u64().unwrap() > 0);
}

#[test]
fn a_run_killed_five_times_and_resumed_is_the_uninterrupted_run() {
    let Some(image) = image() else { return };
    let base = tempfile::tempdir().unwrap();
    let (device, sim) = (base.path().join("device"), base.path().join("sim"));
    let qemu = format!("qemu:{}", image.display());
    let episodes = 120;
    // Kill points, in completed episodes, from a seeded stream.
    let mut rng = Faults(0x5eed_d1ce);
    let mut points: Vec<usize> = (0..5).map(|_| 2 + (rng.next() % 110) as usize).collect();
    points.sort_unstable();
    let rows = |dir: &Path| {
        std::fs::read_to_string(dir.join("episodes.csv"))
            .map_or(0, |t| t.lines().count().saturating_sub(1))
    };
    let mut kills = 0;
    for (k, &point) in points.iter().enumerate() {
        let mut command = Command::new(env!("CARGO_BIN_EXE_pidtune"));
        if k == 0 {
            command.args(["tune", "--loop", &qemu, "--seed", "13", "--episodes", "120"]);
            command.arg("--out").arg(&device);
        } else {
            command.arg("tune").arg("--resume").arg(&device);
        }
        let mut child = command
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let started = Instant::now();
        while rows(&device) < point && started.elapsed() < Duration::from_secs(120) {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
    }
    assert_eq!(kills, 5, "killed at {points:?}");
    assert!(rows(&device) < episodes);
    pidtune(&["tune", "--resume", device.to_str().unwrap()]);
    // The uninterrupted run, on the board and in the simulator.
    let whole = base.path().join("whole");
    let out = whole.to_str().unwrap();
    pidtune(&[
        "tune",
        "--loop",
        &qemu,
        "--seed",
        "13",
        "--episodes",
        "120",
        "--out",
        out,
    ]);
    assert_same_run(&device, &whole);
    simulated(&sim, "13", "120", &[]);
    assert_same_run(&device, &sim);
}

fn frame(request: &Request<'_>) -> Vec<u8> {
    let mut wire = [0u8; MAX_FRAME + 1];
    let len = encode(request, &mut wire).unwrap();
    wire[..len].to_vec()
}

/// The next response from the board, within five seconds.
fn next_response(serial: &mut TcpStream, reader: &mut FrameReader) -> Response {
    serial
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut byte = [0u8];
    loop {
        serial.read_exact(&mut byte).expect("the board answers");
        if let Some(frame) = reader.push(byte[0]) {
            return decode(frame.expect("a frame")).expect("a valid frame");
        }
    }
}

#[test]
fn the_board_refuses_every_malformed_frame_with_its_reason() {
    let Some(image) = image() else { return };
    let mut board = Board::start(image);
    let mut reader = FrameReader::default();
    let boot = match next_response(&mut board.serial, &mut reader) {
        Response::Hello(hello) => hello,
        other => panic!("{other:?}"),
    };
    let table = std::fs::read(firmware_dir().join("table.bin")).unwrap();
    let run = |id, table: &[u8]| {
        frame(&Request::RunEpisode(RunEpisode {
            id,
            setpoint: 7.5,
            supervised: true,
            bumpless_switch: false,
            table,
        }))
    };
    let good = run(1, &table);
    let mut bad_checksum = good.clone();
    let n = bad_checksum.len();
    bad_checksum[n - 3] ^= 0x21; // inside the CRC, still no zero byte
    assert_ne!(bad_checksum[n - 3], 0);
    let mut broken_table = table.clone();
    broken_table[30] ^= 0x04;
    let other_loop = {
        let t = GainTable::<4>::decode(&table).unwrap();
        let t = GainTable::<4>::new(
            t.sample_time(),
            OutputLimits::new(0.0, 100.0).unwrap(),
            t.ranges(),
            t.baseline(),
            t.supervisor(),
            t.entries(),
        )
        .unwrap();
        let mut bytes = vec![0; t.encoded_len()];
        t.encode(&mut bytes).unwrap();
        bytes
    };
    let cases: Vec<(&str, Vec<u8>, &[Reason])> = vec![
        ("bad checksum", bad_checksum, &[Reason::Checksum]),
        // Cut inside a COBS block or at its end.
        (
            "truncated",
            [&good[..good.len() / 2], &[0]].concat(),
            &[Reason::Framing, Reason::Checksum],
        ),
        (
            "oversized",
            [vec![0x42; MAX_FRAME + 10], vec![0]].concat(),
            &[Reason::Oversized],
        ),
        ("not COBS", vec![0x09, 0x01, 0x00], &[Reason::Framing]),
        (
            "table fails its checks",
            run(2, &broken_table),
            &[Reason::Table],
        ),
        (
            "table of another loop",
            run(3, &other_loop),
            &[Reason::Settings],
        ),
    ];
    for (name, bytes, reasons) in cases {
        board.serial.write_all(&bytes).unwrap();
        match next_response(&mut board.serial, &mut reader) {
            Response::Refused(refusal) => {
                assert!(reasons.contains(&refusal.reason), "{name}: {refusal:?}")
            }
            other => panic!("{name}: {other:?}"),
        }
    }
    // A wrong version: the first byte of the frame's contents, CRC made good.
    let wrong_version = {
        let mut raw = good[..good.len() - 1].to_vec();
        let len = cobs::decode_in_place(&mut raw).unwrap();
        raw.truncate(len);
        raw[0] = 9;
        let body = raw.len() - 4;
        let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&raw[..body]);
        raw[body..].copy_from_slice(&crc.to_le_bytes());
        let mut out = vec![0; cobs::max_encoding_length(raw.len())];
        let n = cobs::encode(&raw, &mut out);
        out.truncate(n);
        out.push(0);
        out
    };
    board.serial.write_all(&wrong_version).unwrap();
    match next_response(&mut board.serial, &mut reader) {
        Response::Refused(refusal) => assert_eq!(refusal.reason, Reason::Version),
        other => panic!("{other:?}"),
    }
    // Still the same boot, still serving: the good request runs.
    board.serial.write_all(&good).unwrap();
    let done = loop {
        match next_response(&mut board.serial, &mut reader) {
            Response::Samples(_) => {}
            Response::Done(done) => break done,
            other => panic!("{other:?}"),
        }
    };
    assert_eq!((done.id, done.record.samples, done.cached), (1, 200, false));
    board.serial.write_all(&frame(&Request::Hello)).unwrap();
    match next_response(&mut board.serial, &mut reader) {
        Response::Hello(hello) => assert_eq!(hello.boot_count, boot.boot_count, "no reset"),
        other => panic!("{other:?}"),
    }
}

/// The firmware's episode server, built for the host, behind a TCP
/// listener: serves connections one after another and hangs up for good
/// after `episodes` episodes.
fn host_board(episodes: usize) -> (String, JoinHandle<()>) {
    board(episodes, false)
}

/// A board that hangs up after `episodes` episodes and reboots: the next
/// connection finds a new boot count and an empty cache, and is served
/// without end.
fn rebooting_board(episodes: usize) -> String {
    board(episodes, true).0
}

fn board(episodes: usize, reboot: bool) -> (String, JoinHandle<()>) {
    use link_core::{EpisodeServer, LoopSettings, Served, ServerConfig};
    use pid_core::{GainTableView, PidConfig};
    use supervisor_core::{AnyRule, SupervisorConfig};
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let address = format!("tcp:{}", listener.local_addr().unwrap());
    let serve = std::thread::spawn(move || {
        let table: &'static [u8] = std::fs::read(firmware_dir().join("table.bin"))
            .unwrap()
            .leak();
        let view = GainTableView::new(table).unwrap();
        let pid = PidConfig::new(view.limits(), view.sample_time()).unwrap();
        let supervisor = SupervisorConfig::from_table(&view).unwrap();
        let boot = |boot_count| {
            EpisodeServer::<AnyRule, 256>::new(ServerConfig {
                pid: &pid,
                supervisor: &supervisor,
                settings: LoopSettings::of_table(&view),
                envelope: None,
                build_id: 2,
                boot_count,
                idle_setpoint: 0.0,
                paced: false,
            })
            .unwrap()
        };
        let mut server = boot(1);
        let mut limit = episodes;
        let plant: sim::DiscretePlant<2, 16> = sim::PlantModel::paper()
            .discretize(1.0)
            .unwrap()
            .plant()
            .unwrap();
        let mut process = sim::StandIn(plant);
        let mut served = 0;
        // One connection after another, until `episodes` are served.
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { return };
            let mut buffer = [0u8; 512];
            while served < limit {
                let Ok(n) = stream.read(&mut buffer) else {
                    break;
                };
                if n == 0 {
                    break;
                }
                let mut out = Vec::new();
                for &byte in &buffer[..n] {
                    if let Ok(Some(Served::Episode { .. })) =
                        server.receive(byte, &mut process, &mut out)
                    {
                        served += 1;
                    }
                }
                if stream.write_all(&out).is_err() {
                    break;
                }
            }
            if served >= limit {
                if !reboot || limit == usize::MAX {
                    return;
                }
                server = boot(2);
                limit = usize::MAX;
            }
        }
    });
    (address, serve)
}

#[test]
fn a_run_whose_link_dies_resumes_to_the_uninterrupted_run_and_refuses_another() {
    let base = tempfile::tempdir().unwrap();
    let (device, sim) = (base.path().join("device"), base.path().join("sim"));
    let (address, board) = host_board(21);
    let out = device.to_str().unwrap().to_string();
    let cut = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args([
            "tune",
            "--loop",
            &address,
            "--seed",
            "14",
            "--episodes",
            "40",
        ])
        .args([
            "--link-timeout",
            "0.2",
            "--link-attempts",
            "2",
            "--out",
            &out,
        ])
        .output()
        .unwrap();
    board.join().unwrap();
    let stderr = String::from_utf8_lossy(&cut.stderr);
    // The link's own exit code, and how to go on.
    assert_eq!(cut.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("device link lost"), "{stderr}");
    assert!(
        stderr.contains(&format!("pidtune tune --resume {out}")),
        "{stderr}"
    );
    assert!(
        link(&device)["error"]
            .as_str()
            .unwrap()
            .contains("device link")
    );
    let again = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(["tune", "--seed", "14", "--out", &out])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(
        stderr.contains("holds an unfinished run") && stderr.contains("--resume"),
        "{stderr}"
    );
    // The baseline's episode and 20 training episodes are in the journal.
    let rows = std::fs::read_to_string(device.join("episodes.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + 20);

    // Resumed on another board, which runs only what the journal lacks.
    let (address, board) = host_board(usize::MAX);
    let run_json = device.join("run.json");
    let text = std::fs::read_to_string(&run_json).unwrap();
    let old = serde_json::from_str::<serde_json::Value>(&text).unwrap()["loop"]
        .as_str()
        .unwrap()
        .to_string();
    std::fs::write(&run_json, text.replace(&old, &address)).unwrap();
    // A run.json of another seed is not this run: refused, naming the episode.
    let other_seed = text
        .replace(&old, &address)
        .replace("\"seed\": 14", "\"seed\": 15");
    std::fs::write(&run_json, &other_seed).unwrap();
    let refused = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(["tune", "--resume", &out])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("not the same run"), "{stderr}");
    std::fs::write(&run_json, text.replace(&old, &address)).unwrap();
    pidtune(&["tune", "--resume", &out]);
    drop(board);
    simulated(&sim, "14", "40", &[]);
    assert_same_run(&device, &sim);
    // Only what the journal lacked ran on the second board, and link.json
    // counts every part: the cut one, the refused resume (it connected,
    // then the journal refused the other seed) and the last.
    let link = link(&device);
    assert_eq!(link["episodes"], 40 + 1, "{link}");
    assert_eq!(link["parts"], 3, "{link}");
    let stops = link["earlier_stops"].as_array().unwrap();
    assert!(
        stops[0].as_str().unwrap().contains("device link lost"),
        "{link}"
    );
    assert!(
        stops[1].as_str().unwrap().contains("not the same run"),
        "{link}"
    );
    assert!(link["error"].is_null(), "{link}");

    let again = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(["tune", "--resume", &out])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&again.stderr).contains("has finished"));
    let missing = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(["tune", "--resume"])
        .arg(base.path().join("nowhere"))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no such run directory"));
    assert!(!base.path().join("nowhere").exists());
}

#[test]
fn a_board_that_reboots_mid_run_is_reconnected_and_the_run_goes_on() {
    let base = tempfile::tempdir().unwrap();
    let (device, sim) = (base.path().join("device"), base.path().join("sim"));
    let address = rebooting_board(12);
    let out = device.to_str().unwrap();
    pidtune(&[
        "tune",
        "--loop",
        &address,
        "--seed",
        "14",
        "--episodes",
        "40",
        "--link-timeout",
        "0.2",
        "--link-attempts",
        "3",
        "--out",
        out,
    ]);
    simulated(&sim, "14", "40", &[]);
    assert_same_run(&device, &sim);
    let link = link(&device);
    assert_eq!(link["episodes"], 41, "{link}");
    assert_eq!(link["reconnects"], 1, "{link}");
    assert_eq!(link["resets"], 1, "{link}");
    assert_eq!(link["last_hello"]["boot_count"], 2, "{link}");
}

#[test]
fn the_relay_runs_on_the_board_and_agrees_with_the_model() {
    let (address, board) = host_board(usize::MAX);
    let dir = tempfile::tempdir().unwrap();
    let record = dir.path().join("relay.csv");
    let device: serde_json::Value = serde_json::from_slice(
        &pidtune(&[
            "relay",
            "--loop",
            &address,
            "--record",
            record.to_str().unwrap(),
            "--json",
        ])
        .stdout,
    )
    .unwrap();
    drop(board);
    let model: serde_json::Value =
        serde_json::from_slice(&pidtune(&["relay", "--json"]).stdout).unwrap();
    assert!(
        device["plant"].as_str().unwrap().contains("device"),
        "{device}"
    );
    for key in ["ku", "pu"] {
        let (d, m) = (
            device["measured"][key].as_f64().unwrap(),
            model["measured"][key].as_f64().unwrap(),
        );
        // The board steps the same plant in its own f32 realisation.
        assert!((d / m - 1.0).abs() < 0.01, "{key}: device {d}, model {m}");
        let error = device[format!("{key}_error_pct")].as_f64().unwrap();
        assert!(error.abs() < 5.0, "{key}: {error:+.2} %");
    }
    // The record is the settled oscillation, as identify reads it.
    let text = std::fs::read_to_string(&record).unwrap();
    assert!(text.starts_with("t,u,y\n"));
    assert!(text.lines().count() > 80, "{}", text.lines().count());
}

/// Copies `from` to `to` until `stop` (a pseudo-terminal's master side and
/// a socket, either way round).
fn bridge(
    mut from: impl Read + Send + 'static,
    mut to: impl Write + Send + 'static,
    stop: Arc<AtomicBool>,
) -> JoinHandle<()> {
    std::thread::spawn(move || {
        let mut buffer = [0u8; 1024];
        while !stop.load(Ordering::Relaxed) {
            match from.read(&mut buffer) {
                Ok(0) => return,
                Ok(n) => {
                    if to
                        .write_all(&buffer[..n])
                        .and_then(|()| to.flush())
                        .is_err()
                    {
                        return;
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(_) => return,
            }
        }
    })
}

#[test]
fn a_serial_port_carries_the_same_run() {
    use serialport::{SerialPort, TTYPort};
    let (address, _board) = host_board(usize::MAX);
    let (master, slave) = TTYPort::pair().expect("a pseudo-terminal pair");
    let path = slave.name().expect("the pair's slave has a path");
    let socket = TcpStream::connect(address.trim_start_matches("tcp:")).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let up = bridge(
        master.try_clone_native().unwrap(),
        socket.try_clone().unwrap(),
        Arc::clone(&stop),
    );
    let down = bridge(socket, master, Arc::clone(&stop));
    let base = tempfile::tempdir().unwrap();
    let (device, sim) = (base.path().join("device"), base.path().join("sim"));
    let serial = format!("serial:{path}@115200");
    pidtune(&[
        "tune",
        "--loop",
        &serial,
        "--seed",
        "15",
        "--episodes",
        "30",
        "--out",
        device.to_str().unwrap(),
    ]);
    stop.store(true, Ordering::Relaxed);
    drop(slave);
    let _ = (up.join(), down.join());
    simulated(&sim, "15", "30", &[]);
    assert_same_run(&device, &sim);
    assert_eq!(link(&device)["link"], serial);
}

/// The example device a user copies (`examples/device-tcp`): a nonlinear
/// heater (convection and radiation, a lagging sensor, 0.32 °C steps,
/// noise) served over TCP, starting on its own built-in loop and adopting
/// the host's over the link. Tuned with
/// safe-bo through the link, the final gains are stable with `Ms ≤ 2.2` on
/// the device's own small-signal plant at the setpoint (its energy balance
/// linearised there: a second-order lag the host's first-order model is
/// not), scored by `sim`'s exact loop.
#[test]
fn the_example_heater_device_is_tuned_over_tcp() {
    use device_tcp::{Heater, HeaterSpec, serve};
    let dir = tempfile::tempdir().unwrap();
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/device-tcp/heater.toml");
    let config = config.to_str().unwrap();
    // From nothing: the device starts on its own built-in loop and adopts
    // the host's (no table made for it first).
    let table = HeaterSpec::LAB.own_table(device_tcp::MAX_SAMPLES as u32);
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let address = format!("tcp:{}", listener.local_addr().unwrap());
    let device = std::thread::spawn(move || {
        serve(&listener, &table, Heater::new(HeaterSpec::LAB, 1), Some(1)).unwrap();
    });
    let run = dir.path().join("run");
    let out = pidtune(&[
        "tune",
        "--tuner",
        "safe-bo",
        "--config",
        config,
        "--loop",
        &address,
        "--episodes",
        "15",
        "--seed",
        "1",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    device.join().unwrap();
    assert_eq!(link(&run)["adoptions"], 1, "the host's loop adopted");
    let s = summary(&run);
    assert_eq!(s["switches"], 0, "{s}");
    let gains = final_gains(&s);
    assert_holds_on_the_heater(gains, 20.0);
    // It holds the setpoint with the output the heater's balance predicts.
    let hold = HeaterSpec::LAB.holding_output(20.0);
    assert!((40.0..45.0).contains(&hold), "{hold}");
}

/// The example heater served on a free local port, on its own built-in
/// loop, for `connections` connections: its `tcp:` address and its thread.
/// safe-bo on the example heater over TCP with `loop_file` (written to
/// `dir/name.toml`): its output and its directory.
fn tune_the_heater(
    dir: &Path,
    name: &str,
    loop_file: &str,
    episodes: usize,
    seed: u64,
) -> (Output, PathBuf) {
    use device_tcp::{Heater, HeaterSpec};
    let config = dir.join(format!("{name}.toml"));
    std::fs::write(&config, loop_file).unwrap();
    let (address, device) = heater_device(Heater::new(HeaterSpec::LAB, 1), 1);
    let run = dir.join(name);
    let out = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(["tune", "--tuner", "safe-bo", "--config"])
        .arg(&config)
        .args(["--loop", &address, "--episodes", &episodes.to_string()])
        .args(["--seed", &seed.to_string(), "--out"])
        .arg(&run)
        .output()
        .unwrap();
    device.join().unwrap();
    (out, run)
}

/// [`tune_the_heater`], which must end with no episode switched: its final
/// gains and stdout.
fn tuned_on_the_heater(
    dir: &Path,
    name: &str,
    loop_file: &str,
    episodes: usize,
    seed: u64,
) -> (pid_core::Gains, String, serde_json::Value) {
    let (out, run) = tune_the_heater(dir, name, loop_file, episodes, seed);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = summary(&run);
    assert_eq!(s["switches"], 0, "{s}");
    (
        final_gains(&s),
        String::from_utf8(out.stdout).unwrap(),
        link(&run),
    )
}

/// The example heater's loop files: `heater.toml` with 500 samples (500 of
/// the step and 500 of a load fit its 1024), and `heater-load.toml`.
fn heater_loops() -> (String, String) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/device-tcp");
    let text = std::fs::read_to_string(dir.join("heater.toml"))
        .unwrap()
        .replace("samples = 600", "samples = 500");
    (
        text,
        std::fs::read_to_string(dir.join("heater-load.toml")).unwrap(),
    )
}

/// The errors `r − y` of an episode of `gains` on `process` from rest, the
/// setpoint `r`, for `samples`: from `load_from` on, `load` added to its
/// input. Its reading is a deviation from `y_rest`, as the device's server
/// reads it at `[loop] rest`. The law is SEMANTICS §3 written here in f64
/// (outputs within `limits`), sharing no code with pidtune.
#[allow(clippy::too_many_arguments)]
fn errors_on(
    process: &mut impl link_core::Process,
    gains: pid_core::Gains,
    (r, limits): (f64, [f64; 2]),
    dt: f64,
    samples: usize,
    (load_from, load): (usize, f64),
    y_rest: f64,
) -> Vec<f64> {
    let (kp, ti, td) = (
        f64::from(gains.kp()),
        f64::from(gains.ti()),
        f64::from(gains.td()),
    );
    process.start_episode();
    let (mut integral, mut last_y, mut errors) = (0.0f64, None, Vec::with_capacity(samples));
    for n in 0..samples {
        let y = f64::from(process.measure()) - y_rest;
        let e = r - y;
        let p = kp * e;
        let d = kp * td * (last_y.unwrap_or(y) - y) / dt;
        let inc = if ti > 0.0 { kp * dt / ti * e } else { 0.0 };
        let v = p + integral + inc + d;
        let u = if (v > limits[1] && inc > 0.0) || (v < limits[0] && inc < 0.0) {
            p + integral + d
        } else {
            integral += inc;
            v
        }
        .clamp(limits[0], limits[1]);
        last_y = Some(y);
        errors.push(e);
        let added = if n >= load_from { load } else { 0.0 };
        process.actuate((u + added) as f32);
    }
    errors
}

/// [`errors_on`] the device's own nonlinear heater (its noise seed 1), the
/// setpoint 20 °C above rest, from `load_from` on 10 % of its power lost;
/// read in absolute °C less `reading` when given (a heater that reports
/// absolute units), else as it reports deviations.
fn heater_errors(
    gains: pid_core::Gains,
    samples: usize,
    load_from: usize,
    reading: Option<f64>,
) -> Vec<f64> {
    use device_tcp::{Heater, HeaterSpec};
    let mut heater = Heater::new(HeaterSpec::LAB, 1);
    if reading.is_some() {
        heater = heater.reporting_absolute();
    }
    errors_on(
        &mut heater,
        gains,
        (20.0, [0.0, 100.0]),
        HeaterSpec::LAB.sample_time,
        samples,
        (load_from, -10.0),
        reading.unwrap_or(0.0),
    )
}

/// `gains`' IAE after a load on the device's own heater
/// ([`heater_errors`]): a 20 °C step for 500 samples, then 10 % of its
/// power lost for 500.
fn heater_load_iae(gains: pid_core::Gains) -> f64 {
    let dt = device_tcp::HeaterSpec::LAB.sample_time;
    heater_errors(gains, 1000, 500, None)[500..]
        .iter()
        .map(|e| e.abs() * dt)
        .sum()
}

/// `[objective] load` on the example heater over TCP (protocol 5): the
/// device applies the load step at its actuator and weighs its errors.
///
/// - With the derived baseline (`Kp` 37 %/°C) the model's load response is
///   a few hundredths of a degree, under the sensor's 0.32 °C steps: the
///   device's noise after the load step, weighed as the model's tiny load
///   part, puts the baseline's own episode past `R_bmk`, and the run is
///   refused before it tunes, saying so.
/// - From a cautious baseline whose load response stands above the noise
///   (`heater-load.toml`), the run completes without a switch, and its gains
///   are stable with `Ms ≤ 2.2` on the heater's plant and reject a load on
///   the heater itself ([`heater_load_iae`]) with under half the baseline's
///   IAE. (Against gains tuned on the step alone the load weight does not
///   reliably win here, after 15 episodes on no seed of five: `the_load_weight_against_the_step_alone_on_the_heater`,
///   docs/LOOP.md.)
#[test]
fn the_example_heater_is_tuned_with_a_load_step_unless_its_noise_hides_it() {
    let dir = tempfile::tempdir().unwrap();
    let (text, cautious) = heater_loops();
    let derived = format!("{text}\n[objective]\nload = 1.0\n");
    let (refused, run) = tune_the_heater(dir.path(), "derived", &derived, 15, 1);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    assert!(
        stderr.contains("past the supervisor's threshold λ·R_bmk")
            && stderr.contains("so what the device adds there that the model has not (a sensor's noise and steps) counts as much as the load's response"),
        "{stderr}"
    );
    assert!(!run.join("summary.json").exists());

    let (weighted, stdout, link) = tuned_on_the_heater(dir.path(), "load", &cautious, 15, 1);
    assert!(
        stdout.contains("a load step of -10.0000 (10.0 % of the output range) at sample 500"),
        "{stdout}"
    );
    assert_eq!(link["last_hello"]["protocol"], 6);
    assert_holds_on_the_heater(weighted, 20.0);
    let baseline = pid_core::Gains::new(4.0, 200.0, 0.0).unwrap();
    let (a, b) = (heater_load_iae(baseline), heater_load_iae(weighted));
    eprintln!(
        "load IAE on the heater: {a:.1} °C·s under the baseline, {b:.1} tuned with load 1 ({weighted:?})"
    );
    assert!(b < 0.5 * a, "{b} against {a}");
}

/// The figures of docs/LOOP.md's table: seeds 1–5 of safe-bo on the
/// example heater, 15 and 40 episodes, from `heater-load.toml`'s baseline
/// with and without the load weight, each final gain set's load IAE on the
/// heater itself. A measurement, run on request: `cargo test --release -p
/// trainer --test device_loop -- --ignored --nocapture
/// the_load_weight_against_the_step_alone_on_the_heater`.
#[test]
#[ignore = "a measurement (20 runs): docs/LOOP.md's table"]
fn the_load_weight_against_the_step_alone_on_the_heater() {
    let dir = tempfile::tempdir().unwrap();
    let (_, weighted) = heater_loops();
    let step_only = weighted.replace("[objective]\nload = 1.0", "");
    assert_ne!(step_only, weighted);
    for episodes in [15, 40] {
        for seed in 1..=5 {
            let mut row = format!("episodes {episodes}, seed {seed}:");
            for (name, loop_file) in [("step alone", &step_only), ("load 1", &weighted)] {
                let tag = format!("{}-{episodes}-{seed}", name.replace(' ', "-"));
                let (gains, _, _) =
                    tuned_on_the_heater(dir.path(), &tag, loop_file, episodes, seed);
                row += &format!(
                    " {name} load IAE {:.1} (Kp {:.2}, τI {:.1}, τD {:.2});",
                    heater_load_iae(gains),
                    gains.kp(),
                    gains.ti(),
                    gains.td()
                );
            }
            println!("{row}");
        }
    }
}

fn heater_device(heater: device_tcp::Heater, connections: usize) -> (String, JoinHandle<()>) {
    use device_tcp::{HeaterSpec, MAX_SAMPLES, serve};
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let address = format!("tcp:{}", listener.local_addr().unwrap());
    let device = std::thread::spawn(move || {
        let own = HeaterSpec::LAB.own_table(MAX_SAMPLES as u32);
        serve(&listener, &own, heater, Some(connections)).unwrap();
    });
    (address, device)
}

/// `pidtune commission --loop ADDRESS ARGS --out LOOP_FILE`, which must be
/// refused in one line with exit 2 after `device` has served it: that line.
fn refused_commission(
    address: &str,
    args: &[&str],
    loop_file: &Path,
    device: JoinHandle<()>,
) -> String {
    let refused = Command::new(env!("CARGO_BIN_EXE_pidtune"))
        .args(["commission", "--loop", address])
        .args(args)
        .arg("--out")
        .arg(loop_file)
        .output()
        .unwrap();
    device.join().unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr).into_owned();
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    stderr
}

/// `gains` are stable with `Ms ≤ 2.2` on the example heater's own
/// small-signal plant `rise` °C above ambient: its energy balance
/// linearised there (a second-order lag, which no model of the host's
/// was), scored by `sim`'s exact loop.
fn assert_holds_on_the_heater(gains: pid_core::Gains, rise: f64) {
    use device_tcp::HeaterSpec;
    let (k, lag, sensor) = HeaterSpec::LAB.linearised(rise);
    let truth = sim::PlantModel::sopdt(k, lag, sensor, 0.0)
        .unwrap()
        .discretize(HeaterSpec::LAB.sample_time)
        .unwrap();
    let closed_loop = sim::stability::ClosedLoop::new(&truth);
    assert!(closed_loop.spectral_radius(gains) < 1.0, "{gains:?}");
    let ms = closed_loop.margins(gains).max_sensitivity;
    eprintln!("final {gains:?}: Ms {ms:.3} on the device's plant linearised at the setpoint");
    assert!(ms <= 2.2, "Ms {ms} on the device's plant");
}

/// From nothing but the device: `commission` runs a bump test on the
/// example heater (its own built-in loop), reporting absolute °C as most
/// firmware does, identifies the record at the rest it measured, and
/// verifies the certified baseline with one episode on it, which the
/// device runs in deviations from that rest (protocol 4); `tune` then
/// runs on the loop file it wrote. The final gains hold on the heater's
/// own plant, no episode after the baseline's switched, and the device's
/// best episode is within 5 % of the model's constrained optimum.
#[test]
fn the_example_heater_is_commissioned_from_nothing_and_tuned() {
    use device_tcp::{Heater, HeaterSpec};
    let dir = tempfile::tempdir().unwrap();
    let (address, device) = heater_device(Heater::new(HeaterSpec::LAB, 1).reporting_absolute(), 3);
    let loop_file = dir.path().join("heater.loop.toml");
    let commissioned: serde_json::Value = serde_json::from_slice(
        &pidtune(&[
            "commission",
            "--loop",
            &address,
            "--step",
            "40",
            "--setpoint",
            "20",
            "--out",
            loop_file.to_str().unwrap(),
            "--json",
        ])
        .stdout,
    )
    .unwrap();
    let v = &commissioned["verification"];
    let ratio = v["mse_device"].as_f64().unwrap() / v["mse_model"].as_f64().unwrap();
    assert!((0.5..2.0).contains(&ratio), "{v}");
    // The rest it measured: the room's 20 °C, within a sensor step; the
    // episode started there, so at 0 in the loop's deviations.
    let identified = &commissioned["identify"];
    let (u_rest, y_rest) = (
        identified["u_rest"].as_f64().unwrap(),
        identified["y_rest"].as_f64().unwrap(),
    );
    assert_eq!(u_rest, 0.0);
    let text = std::fs::read_to_string(&loop_file).unwrap();
    assert!(
        text.contains(&format!("rest = [0.0, {y_rest:?}]")),
        "{text}"
    );
    assert!(
        (y_rest - HeaterSpec::LAB.ambient).abs() <= HeaterSpec::LAB.quantum,
        "{y_rest}"
    );
    assert!(
        v["y0_device"].as_f64().unwrap().abs() <= HeaterSpec::LAB.quantum,
        "{v}"
    );
    assert!(dir.path().join("heater.loop.bump.csv").exists());
    let run = dir.path().join("run");
    pidtune(&[
        "tune",
        "--tuner",
        "safe-bo",
        "--config",
        loop_file.to_str().unwrap(),
        "--loop",
        &address,
        "--episodes",
        "15",
        "--seed",
        "1",
        "--out",
        run.to_str().unwrap(),
    ]);
    device.join().unwrap();
    let s = summary(&run);
    assert_eq!(s["switches"], 0, "{s}");
    let gains = final_gains(&s);
    assert_holds_on_the_heater(gains, 20.0);
    // Within 5 % of the heater's own constrained optimum: the episode's
    // MSE on the heater itself ([`heater_errors`], read at the rest the
    // loop file holds), least over the loop's ranges among gains stable
    // with `Ms` within the run's bound on the heater's plant linearised at
    // the setpoint, found by a grid and a pattern search here.
    let samples = s["config"]["loop"]["samples"].as_u64().unwrap() as usize;
    let mse = |g: pid_core::Gains| {
        let e = heater_errors(g, samples, usize::MAX, Some(y_rest));
        e.iter().map(|e| e * e).sum::<f64>() / samples as f64
    };
    let ranges: Vec<[f64; 2]> = s["loop"]["ranges"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| [r[0].as_f64().unwrap(), r[1].as_f64().unwrap()])
        .collect();
    let (k, lag, sensor) = HeaterSpec::LAB.linearised(20.0);
    let truth = sim::PlantModel::sopdt(k, lag, sensor, 0.0)
        .unwrap()
        .discretize(HeaterSpec::LAB.sample_time)
        .unwrap();
    let closed_loop = sim::stability::ClosedLoop::new(&truth);
    let optimum = constrained_optimum(&ranges, s["max_ms"].as_f64().unwrap(), &closed_loop, mse);
    let (tuned, best) = (mse(gains), mse(optimum));
    eprintln!(
        "on the heater: the final gains' MSE {tuned:.4}, its constrained optimum's {best:.4} \
         ({optimum:?}); the model's optimum {}",
        s["optimum"]["mse"]
    );
    assert!(tuned <= 1.05 * best, "{tuned} against {best}");
}

/// The least `cost` over `ranges` (Kp, τI, τD) among gains stable with
/// `Ms ≤ max_ms` in `closed_loop` (the device's plant): a 9³ grid, then a
/// pattern search from its best point.
fn constrained_optimum(
    ranges: &[[f64; 2]],
    max_ms: f64,
    closed_loop: &sim::stability::ClosedLoop,
    cost: impl Fn(pid_core::Gains) -> f64,
) -> pid_core::Gains {
    let score = |x: [f64; 3]| -> Option<(f64, pid_core::Gains)> {
        let inside = x.iter().zip(ranges).all(|(v, r)| (r[0]..=r[1]).contains(v));
        let g = pid_core::Gains::new(x[0] as f32, x[1] as f32, x[2] as f32).ok()?;
        let admissible = inside
            && x[0] > 0.0
            && closed_loop.spectral_radius(g) < 1.0
            && closed_loop.margins(g).max_sensitivity <= max_ms;
        admissible.then(|| (cost(g), g))
    };
    let mut best: Option<([f64; 3], f64)> = None;
    let at = |r: [f64; 2], i: usize| r[0] + (r[1] - r[0]) * i as f64 / 8.0;
    for i in 0..9 {
        for j in 0..9 {
            for l in 0..9 {
                let x = [at(ranges[0], i), at(ranges[1], j), at(ranges[2], l)];
                if let Some((c, _)) = score(x)
                    && best.is_none_or(|(_, b)| c < b)
                {
                    best = Some((x, c));
                }
            }
        }
    }
    let (mut x, mut c) = best.expect("an admissible gain set on the grid");
    let mut step: Vec<f64> = ranges.iter().map(|r| (r[1] - r[0]) / 16.0).collect();
    while step
        .iter()
        .zip(ranges)
        .any(|(s, r)| *s > 1e-3 * (r[1] - r[0]))
    {
        let mut moved = false;
        for d in 0..3 {
            for sign in [1.0, -1.0] {
                let mut y = x;
                y[d] += sign * step[d];
                if let Some((cy, _)) = score(y)
                    && cy < c
                {
                    (x, c, moved) = (y, cy, true);
                }
            }
        }
        if !moved {
            step.iter_mut().for_each(|s| *s /= 2.0);
        }
    }
    score(x).expect("the search stays admissible").1
}

/// A relay on the example heater, whose ±20 % of power moves its
/// 0.32 °C sensor by one step, measures the quantiser, not the plant:
/// `commission --relay` refuses it in one line, with the records written
/// and no loop file. A relay outside the heater's outputs is refused
/// before anything runs.
#[test]
fn a_relay_lost_in_the_sensors_steps_is_refused_at_commissioning() {
    use device_tcp::{Heater, HeaterSpec};
    let dir = tempfile::tempdir().unwrap();
    let (address, device) = heater_device(Heater::new(HeaterSpec::LAB, 1), 1);
    let loop_file = dir.path().join("heater.loop.toml");
    // A relay the heater's outputs cannot give (20 ± 30 % of power) is
    // refused before the bump runs: no record is written.
    let (early, first) = heater_device(Heater::new(HeaterSpec::LAB, 1), 1);
    let args = ["--step", "40", "--relay", "--relay-amplitude", "30"];
    let stderr = refused_commission(&early, &args, &loop_file, first);
    assert!(stderr.contains("the relay around 20 ± 30"), "{stderr}");
    assert!(!dir.path().join("heater.loop.bump.csv").exists());
    let stderr = refused_commission(&address, &["--step", "40", "--relay"], &loop_file, device);
    assert!(stderr.contains("is lost in the measurement"), "{stderr}");
    assert!(stderr.contains("y's steps of 0.32"), "{stderr}");
    assert!(dir.path().join("heater.loop.relay.csv").exists());
    assert!(!loop_file.exists());
}

/// `tune` on a device whose readings are not in the loop file's units
/// stops at the baseline's episode, before anything is tuned, in one line
/// that says what disagrees with the model: a heater reporting absolute °C
/// for a loop in deviations from ambient (it starts 20 °C from rest), and
/// one reporting tenths of a degree (its baseline's cost is the model's
/// many times over).
#[test]
fn tune_refuses_a_device_in_other_units_than_its_loop_file() {
    use device_tcp::{Heater, HeaterSpec};
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/device-tcp/heater.toml");
    for (heater, said) in [
        (
            Heater::new(HeaterSpec::LAB, 1).reporting_absolute(),
            "the device reports y in other units or from another rest than the loop file's",
        ),
        (
            Heater::new(HeaterSpec::LAB, 1).reporting_in(10.0),
            "the device's y is not in the loop file's units or scale",
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let (address, device) = heater_device(heater, 1);
        let refused = Command::new(env!("CARGO_BIN_EXE_pidtune"))
            .args([
                "tune",
                "--tuner",
                "safe-bo",
                "--episodes",
                "3",
                "--loop",
                &address,
            ])
            .arg("--config")
            .arg(&config)
            .arg("--out")
            .arg(dir.path().join("run"))
            .output()
            .unwrap();
        device.join().unwrap();
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert_eq!(refused.status.code(), Some(2), "{stderr}");
        let error: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
        assert_eq!(error.len(), 1, "{stderr}");
        assert!(error[0].contains(said), "{stderr}");
        assert!(!dir.path().join("run/gains.bin").exists());
    }
}

/// A device that is not at the rest its bump measured when an episode
/// starts (the room warmed by 5 °C: the episode starts a quarter of the
/// setpoint away) is refused at commissioning, in one line that says so,
/// and no loop file is written.
#[test]
fn a_device_away_from_its_rest_is_refused_at_commissioning() {
    use device_tcp::{Heater, HeaterSpec};
    let dir = tempfile::tempdir().unwrap();
    let (address, device) = heater_device(
        Heater::new(HeaterSpec::LAB, 1)
            .reporting_absolute()
            .drifting(5.0),
        2,
    );
    let loop_file = dir.path().join("heater.loop.toml");
    let stderr = refused_commission(
        &address,
        &["--step", "40", "--setpoint", "20"],
        &loop_file,
        device,
    );
    assert!(
        stderr.contains("the device is not at that rest when an episode starts"),
        "{stderr}"
    );
    assert!(!loop_file.exists());
}
