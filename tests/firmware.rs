//! Firmware in the loop: builds `tests/firmware` for thumbv7em-none-eabihf,
//! runs it on QEMU's mps2-an386 (Cortex-M4) and compares every run with the
//! host simulation of the same case, bit for bit.
//!
//! Exact equality is expected, not a tolerance: both sides execute the same
//! Rust source with IEEE-754 binary32 arithmetic in the same order (Rust
//! never contracts `a*b + c` into a fused multiply-add, the Cortex-M4F FPU
//! runs with flush-to-zero and default-NaN off after reset), and the plant
//! matrices are the same constants (`src/plant.rs`, generated from `sim`).
//!
//! Skipped, loudly, only when `qemu-system-arm` is absent; CI installs it.
//! `PIDTUNE_REGENERATE=1` rewrites `tests/firmware/src/plant.rs`.

use pid_core::{GainTable, Gains, OutputLimits, PidConfig};
use sim::{DiscretePlant, PlantModel, StepTest, run_step_test};
use std::fmt::Write as _;
use std::process::Command;
use supervisor_core::{
    AnyRule, Divergence, PaperOnly, Rule, RuleState, SupervisedPid, SupervisorConfig, Trajectory,
};

#[path = "support/firmware.rs"]
mod support;
use support::{build_firmware, firmware_dir, have_qemu};

fn plant() -> DiscretePlant<2, 16> {
    PlantModel::paper()
        .discretize(1.0)
        .unwrap()
        .plant()
        .unwrap()
}

fn plant_source() -> String {
    let p = plant();
    let (a, b, c) = p.matrices();
    let bits = |v: &[f32]| {
        v.iter()
            .map(|x| format!("{:#010x}", x.to_bits()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "//! The paper's plant 0.3 e^(-10s)/(25s^2 + 10s + 1), discretised by exact ZOH at 1 s on the\n\
         //! host (`sim`), as f32 bit patterns. Generated: `PIDTUNE_REGENERATE=1 cargo test -p trainer\n\
         //! --test firmware`; that test fails if this file and `sim` disagree.\n\n\
         use sim::DiscretePlant;\n\n\
         const A: [[u32; 2]; 2] = [[{}], [{}]];\n\
         const B: [u32; 2] = [{}];\n\
         const C: [u32; 2] = [{}];\n\
         const DELAY: usize = {};\n\n\
         /// The plant at rest.\n\
         pub fn paper() -> DiscretePlant<2, 16> {{\n    \
             let f = f32::from_bits;\n    \
             let a = [[f(A[0][0]), f(A[0][1])], [f(A[1][0]), f(A[1][1])]];\n    \
             match DiscretePlant::new(a, B.map(f), C.map(f), DELAY) {{\n        \
                 Ok(plant) => plant,\n        \
                 Err(_) => panic!(\"generated plant constants are finite\"),\n    \
             }}\n\
         }}\n",
        bits(&a[0]),
        bits(&a[1]),
        bits(b),
        bits(c),
        p.delay()
    )
}

/// The line the firmware prints for one run.
fn host_run<S: RuleState>(
    name: &str,
    c: &mut SupervisedPid<'_, S>,
    explored: Gains,
    extra: &str,
) -> String {
    let mut plant = plant();
    let mut digest = 0x811c_9dc5u32;
    let mut add = |v: f32| {
        for byte in v.to_bits().to_le_bytes() {
            digest ^= u32::from(byte);
            digest = digest.wrapping_mul(0x0100_0193);
        }
    };
    let record = run_step_test(
        &mut plant,
        c,
        StepTest::PAPER,
        None,
        || 0.0,
        |_, y, u| {
            add(y);
            add(u);
        },
    );
    let g = if record.switched_at.is_some() {
        sim::paper_baseline()
    } else {
        explored
    };
    let mut line = format!(
        "run={name} mse={:#010x} switched=",
        record.running_reward.to_bits()
    );
    match record.switched_at {
        Some(n) => write!(line, "{n}").unwrap(),
        None => line.push('-'),
    }
    write!(
        line,
        " digest={digest:#010x} implemented={:#010x},{:#010x},{:#010x}{extra}",
        g.kp().to_bits(),
        g.ti().to_bits(),
        g.td().to_bits()
    )
    .unwrap();
    line
}

/// The lines of the image's runs: `table`, then (the any-rule image) the
/// version 2 `rule_table` after the others.
fn host_lines<S: RuleState>(
    table: &[u8],
    rule_table: Option<&[u8]>,
    supervisor: &SupervisorConfig,
) -> Vec<String> {
    host_lines_with::<S>(&paper_pid(), table, rule_table, supervisor)
}

/// The images' controller configuration: Case 2 limits, `Δt = 1 s`.
fn paper_pid() -> PidConfig {
    PidConfig::new(OutputLimits::new(-20.0, 100.0).unwrap(), 1.0).unwrap()
}

/// [`host_lines`] with the controller configured by `pid`.
fn host_lines_with<S: RuleState>(
    pid: &PidConfig,
    table: &[u8],
    rule_table: Option<&[u8]>,
    supervisor: &SupervisorConfig,
) -> Vec<String> {
    let baseline = sim::paper_baseline();
    let mut c = SupervisedPid::<S>::with_rule_state(pid, supervisor).unwrap();
    c.start_episode(baseline).unwrap();
    let mut lines = vec![host_run("baseline", &mut c, baseline, "")];
    lines.push(table_run("table", &mut c, table));
    let unstable = Gains::new(9.0, 3.0, 1.0).unwrap();
    c.start_episode(unstable).unwrap();
    lines.push(host_run("unstable", &mut c, unstable, ""));
    let mut corrupted = table.to_vec();
    corrupted[80] ^= 0x10;
    let reason = c
        .load_table(&corrupted, 0.3)
        .expect_err("a corrupted table is refused");
    lines.push(host_run(
        "corrupted",
        &mut c,
        baseline,
        &format!(" refused=\"{reason}\""),
    ));
    if let Some(rule_table) = rule_table {
        lines.push(table_run("rule-table", &mut c, rule_table));
    }
    lines
}

/// The image's `table_test`: the step test from `table`'s gains at
/// schedule 0.3 or, refused, from the baseline, with the reason.
fn table_run<S: RuleState>(name: &str, c: &mut SupervisedPid<'_, S>, table: &[u8]) -> String {
    match c.load_table(table, 0.3) {
        Ok(gains) => host_run(name, c, gains, ""),
        Err(e) => host_run(name, c, sim::paper_baseline(), &format!(" refused=\"{e}\"")),
    }
}

/// The any-rule image's constant rule.
mod combined_rule {
    include!("firmware/src/combined_rule.rs");
}

#[test]
fn plant_constants_match_the_host_discretisation() {
    let path = firmware_dir().join("src/plant.rs");
    let expected = plant_source();
    if std::env::var_os("PIDTUNE_REGENERATE").is_some() {
        std::fs::write(&path, &expected).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert_eq!(
        committed, expected,
        "tests/firmware/src/plant.rs is stale: run PIDTUNE_REGENERATE=1 cargo test -p trainer --test firmware"
    );
}

#[test]
fn embedded_table_is_valid() {
    let table = std::fs::read(firmware_dir().join("table.bin")).unwrap();
    let decoded = GainTable::<4>::decode(&table).expect("table.bin decodes");
    assert_eq!(decoded.baseline(), sim::paper_baseline());
    assert_eq!(decoded.sample_time(), 1.0);
}

/// Builds the image with `features` into its own target directory, runs it
/// on QEMU, and returns what it printed.
fn run_image(features: &[&str], target: &str) -> Option<String> {
    if !have_qemu() {
        eprintln!("\n!!! SKIPPED the firmware test: qemu-system-arm is not installed !!!\n");
        return None;
    }
    let dir = firmware_dir();
    build_firmware(&[&["--target-dir", target], features].concat());
    let elf = dir
        .join(target)
        .join("thumbv7em-none-eabihf/release/firmware");
    let run = Command::new("qemu-system-arm")
        .args([
            "-cpu",
            "cortex-m4",
            "-machine",
            "mps2-an386",
            "-nographic",
            "-semihosting-config",
            "enable=on,target=native",
            "-kernel",
        ])
        .arg(&elf)
        .output()
        .expect("qemu runs");
    let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(
        run.status.success(),
        "firmware exited with {:?}:\n{stdout}\n{}",
        run.status,
        String::from_utf8_lossy(&run.stderr)
    );
    Some(stdout)
}

fn check_device(stdout: &str, host: &[String]) {
    let device: Vec<&str> = stdout.lines().filter(|l| l.starts_with("run=")).collect();
    assert_eq!(device, host, "device (left) and host (right) differ");
    assert!(
        !device[1].contains("refused"),
        "the image's table: {}",
        device[1]
    );
    assert!(
        device[2].contains("switched=") && !device[2].contains("switched=-"),
        "the unstable proposal must switch"
    );
    assert!(
        device[3].contains("refused=\"gain table refused: checksum mismatch"),
        "{}",
        device[3]
    );
    assert!(stdout.contains("size SupervisedPid="));
}

#[test]
fn firmware_matches_the_host_bit_for_bit() {
    let Some(stdout) = run_image(&[], "target") else {
        return;
    };
    let table = std::fs::read(firmware_dir().join("table.bin")).unwrap();
    let supervisor = SupervisorConfig::new(sim::paper_baseline(), 15.0, 1.0, 200).unwrap();
    check_device(&stdout, &host_lines::<PaperOnly>(&table, None, &supervisor));
}

/// The image with a setpoint weight and a derivative filter (feature
/// `controller-form`: `b = 0.6`, `τf = 0.5 s`, the constants of
/// `tests/firmware/src/main.rs`, on the any-rule image): the same bits as
/// the host's law with the same options, reading the version 3 table
/// `table-form.bin` trained for them — other bits than the plain law's, so
/// the options ran — and refusing the plain version 2 table.
#[test]
fn firmware_with_a_setpoint_weight_and_a_filter_matches_the_host_bit_for_bit() {
    let dir = firmware_dir();
    let table = std::fs::read(dir.join("table-form.bin")).unwrap();
    let rules = std::fs::read(dir.join("table-combined.bin")).unwrap();
    let view = pid_core::GainTableView::new(&table).unwrap();
    assert_eq!(view.version(), 3);
    let form = view.controller();
    assert_eq!((form.setpoint_weight, form.derivative_filter), (0.6, 0.5));
    let pid = view.pid_config().unwrap();
    let supervisor =
        SupervisorConfig::from_table(&pid_core::GainTableView::new(&rules).unwrap()).unwrap();
    let host = host_lines_with::<AnyRule>(&pid, &table, Some(&rules), &supervisor);
    let plain = host_lines_with::<AnyRule>(&paper_pid(), &table, Some(&rules), &supervisor);
    assert_ne!(host[0], plain[0], "b and τf change the baseline's episode");
    // Each law refuses the table of the other.
    assert!(!host[1].contains("refused"), "{}", host[1]);
    assert!(plain[1].contains("another setpoint weight"), "{}", plain[1]);
    assert!(host[4].contains("another setpoint weight"), "{}", host[4]);
    let Some(stdout) = run_image(&["--features", "controller-form"], "target/any-rule") else {
        return;
    };
    check_device(&stdout, &host);
}

/// The image with every rule, configured with the combined rule of the
/// version 2 table it also reads, or with one part of it, or with that rule
/// read from the table at boot: the same bits as the host's `AnyRule`, and
/// under the combined rule the unstable proposal switched earlier than under
/// the paper's.
#[test]
fn firmware_with_every_rule_matches_the_host_bit_for_bit() {
    let dir = firmware_dir();
    let table = std::fs::read(dir.join("table.bin")).unwrap();
    let rules = std::fs::read(dir.join("table-combined.bin")).unwrap();
    let view = pid_core::GainTableView::new(&rules).unwrap();
    let supervisor = SupervisorConfig::from_table(&view).unwrap();
    let (rises, decay, floor) = combined_rule::DIVERGENCE;
    let trajectory = Trajectory::new(combined_rule::trajectory()).unwrap();
    let divergence = Divergence::new(rises, decay, floor).unwrap();
    assert_eq!(
        *supervisor.rule(),
        Rule::Combined(trajectory, divergence),
        "tests/firmware/src/combined_rule.rs is not table-combined.bin's rule"
    );
    let under = |rule| supervisor.with_rule(rule).unwrap();
    let host = host_lines::<AnyRule>(&table, Some(&rules), &supervisor);
    let images = [
        ("any-rule", host.clone()),
        ("table-config", host.clone()),
        (
            "rule-trajectory",
            host_lines::<AnyRule>(&table, Some(&rules), &under(Rule::Trajectory(trajectory))),
        ),
        (
            "rule-divergence",
            host_lines::<AnyRule>(&table, Some(&rules), &under(Rule::Divergence(divergence))),
        ),
    ];
    for (feature, expected) in images {
        // One target directory: the images differ in the firmware crate only.
        let Some(stdout) = run_image(&["--features", feature], "target/any-rule") else {
            return;
        };
        check_device(&stdout, &expected);
    }
    let paper = SupervisorConfig::new(sim::paper_baseline(), 15.0, 1.0, 200).unwrap();
    let switch = |line: &str| {
        line.split("switched=")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|n| n.parse::<u32>().ok())
    };
    let under_paper = host_lines::<PaperOnly>(&table, None, &paper);
    assert!(
        switch(&host[2]) < switch(&under_paper[2]),
        "{} vs {}",
        host[2],
        under_paper[2]
    );
}
