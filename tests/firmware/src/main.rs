//! The paper's step test on an emulated Cortex-M4: the real `pid-core`,
//! `supervisor-core` and `sim`'s `no_std` plant stepping, a gain table from
//! the trainer embedded with `include_bytes!`. Prints one line per run; the
//! host test `tests/firmware.rs` runs the same cases on the host and expects
//! the same bits.
#![no_std]
#![no_main]

#[cfg(all(feature = "any-rule", not(feature = "table-config")))]
mod combined_rule;
#[cfg(all(feature = "rule-trajectory", feature = "rule-divergence"))]
compile_error!("features rule-trajectory and rule-divergence exclude each other");
mod plant;

use core::fmt::Write as _;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use panic_semihosting as _;
use pid_core::{Gains, OutputLimits, PidConfig};
use sim::{DiscretePlant, StepTest, run_step_test};
use supervisor_core::{SupervisedPid, SupervisorConfig};

/// A table written by `pidtune tune --seed 1` (docs/GAIN-TABLE.md).
#[cfg(not(feature = "controller-form"))]
static TABLE: &[u8] = include_bytes!("../table.bin");
/// A version 3 table trained for the image's setpoint weight and filter
/// (feature `controller-form`; `tests/firmware/README.md` gives the command).
#[cfg(feature = "controller-form")]
static TABLE: &[u8] = include_bytes!("../table-form.bin");

/// The rule state the image's controller keeps: the paper's rule only, or
/// every rule (feature `any-rule`).
#[cfg(not(feature = "any-rule"))]
type RuleState = supervisor_core::PaperOnly;
#[cfg(feature = "any-rule")]
type RuleState = supervisor_core::AnyRule;

type Controller<'a> = SupervisedPid<'a, RuleState>;

/// A version 2 table of the combined rule, written by `pidtune tune --case 2
/// --preset safe-bo --episodes 20 --seed 1 --rule combined`: the image reads
/// it as it reads `TABLE`, and runs its rule (`combined_rule.rs`).
#[cfg(feature = "any-rule")]
static RULE_TABLE: &[u8] = include_bytes!("../table-combined.bin");

/// Calls of the update in the instruction-count loop.
const COUNTED_CALLS: u32 = 1000;

/// FNV-1a over the bits of every `y` and `u`.
struct Digest(u32);

impl Digest {
    fn add(&mut self, value: f32) {
        for byte in value.to_bits().to_le_bytes() {
            self.0 ^= u32::from(byte);
            self.0 = self.0.wrapping_mul(0x0100_0193);
        }
    }
}

/// Unwraps in the compiler: an invalid constant does not build (the
/// README's firmware example uses the same pattern).
const fn checked<T: Copy, E: Copy>(result: Result<T, E>) -> T {
    match result {
        Ok(value) => value,
        Err(_) => panic!("invalid controller configuration"),
    }
}

const BASELINE: Gains = checked(Gains::new(4.56, 8.85, 5.90));
/// Case 2 limits, `Δt = 1 s`: in flash, checked at compile time.
#[cfg(not(feature = "controller-form"))]
static PID: PidConfig = checked(PidConfig::new(
    checked(OutputLimits::new(-20.0, 100.0)),
    1.0,
));
/// The same with a setpoint weight `b = 0.6` and a derivative filter of
/// `τf = 0.5 s` (feature `controller-form`; `tests/firmware.rs` runs the host
/// with the same constants).
#[cfg(feature = "controller-form")]
static PID: PidConfig = checked(
    checked(
        checked(PidConfig::new(
            checked(OutputLimits::new(-20.0, 100.0)),
            1.0,
        ))
        .with_derivative_filter(0.5),
    )
    .with_setpoint_weight(0.6),
);
#[cfg(not(feature = "any-rule"))]
static SUPERVISOR: SupervisorConfig = checked(SupervisorConfig::new(BASELINE, 15.0, 1.0, 200));
/// The same under `RULE_TABLE`'s combined rule (or, features
/// `rule-trajectory` and `rule-divergence`, one of its parts): in flash,
/// checked at compile time, as firmware that ships with its rule keeps it
/// (feature `table-config` reads it from the table at boot instead).
#[cfg(all(feature = "any-rule", not(feature = "table-config")))]
static SUPERVISOR: SupervisorConfig = {
    use supervisor_core::{Divergence, Rule, Trajectory};
    let (rises, decay, floor) = combined_rule::DIVERGENCE;
    let trajectory = checked(Trajectory::new(combined_rule::trajectory()));
    let divergence = checked(Divergence::new(rises, decay, floor));
    let rule = if cfg!(feature = "rule-trajectory") {
        Rule::Trajectory(trajectory)
    } else if cfg!(feature = "rule-divergence") {
        Rule::Divergence(divergence)
    } else {
        Rule::Combined(trajectory, divergence)
    };
    checked(checked(SupervisorConfig::new(BASELINE, 15.0, 1.0, 200)).with_rule(rule))
};

fn step_test(
    out: &mut hio::HostStream,
    name: &str,
    c: &mut Controller<'_>,
    explored: Gains,
    extra: core::fmt::Arguments<'_>,
) {
    let mut plant: DiscretePlant<2, 16> = plant::paper();
    let mut digest = Digest(0x811c_9dc5);
    let record = run_step_test(
        &mut plant,
        c,
        StepTest::PAPER,
        None,
        || 0.0,
        |_, y, u| {
            digest.add(y);
            digest.add(u);
        },
    );
    let g = if record.switched_at.is_some() {
        BASELINE
    } else {
        explored
    };
    let _ = write!(
        out,
        "run={name} mse={:#010x} switched=",
        record.running_reward.to_bits()
    );
    match record.switched_at {
        Some(n) => {
            let _ = write!(out, "{n}");
        }
        None => {
            let _ = write!(out, "-");
        }
    }
    let _ = writeln!(
        out,
        " digest={:#010x} implemented={:#010x},{:#010x},{:#010x}{extra}",
        digest.0,
        g.kp().to_bits(),
        g.ti().to_bits(),
        g.td().to_bits()
    );
}

/// Starts an episode from `table` at scheduling value 0.3, the table's
/// gains or, refused, the baseline, and runs the step test.
fn table_test(out: &mut hio::HostStream, name: &str, c: &mut Controller<'_>, table: &[u8]) {
    // Folded by the optimiser for this table unless `opaque-table`.
    let (table, schedule) = if cfg!(feature = "opaque-table") {
        core::hint::black_box((table, 0.3))
    } else {
        (table, 0.3)
    };
    match c.load_table(table, schedule) {
        Ok(gains) => step_test(out, name, c, gains, format_args!("")),
        Err(e) => step_test(out, name, c, BASELINE, format_args!(" refused=\"{e}\"")),
    }
}

/// One supervised update, kept out of line so that the host test can count
/// the instructions executed inside it under QEMU.
#[inline(never)]
#[unsafe(no_mangle)]
fn counted_update(c: &mut Controller<'_>, setpoint: f32, measurement: f32) -> f32 {
    c.update(setpoint, measurement)
        .unwrap_or_else(|fault| fault.output)
}

#[entry]
fn main() -> ! {
    let Ok(mut out) = hio::hstdout() else {
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    };

    #[cfg(not(feature = "table-config"))]
    let supervisor = &SUPERVISOR;
    // The same configuration, read from the table at boot.
    #[cfg(feature = "table-config")]
    let supervisor = &match pid_core::GainTableView::new(RULE_TABLE) {
        Ok(table) => match SupervisorConfig::from_table(&table) {
            Ok(config) => config,
            Err(_) => panic!("the rule table's supervisor is refused"),
        },
        Err(_) => panic!("the rule table is refused"),
    };
    let Ok(mut c) = Controller::with_rule_state(&PID, supervisor) else {
        panic!("the baseline overflows the discrete law");
    };
    let _ = c.start_episode(BASELINE);
    step_test(&mut out, "baseline", &mut c, BASELINE, format_args!(""));

    table_test(&mut out, "table", &mut c, TABLE);

    let unstable = checked(Gains::new(9.0, 3.0, 1.0));
    let _ = c.start_episode(unstable);
    step_test(&mut out, "unstable", &mut c, unstable, format_args!(""));

    let mut corrupted = [0u8; 256];
    let len = TABLE.len().min(corrupted.len());
    corrupted[..len].copy_from_slice(&TABLE[..len]);
    corrupted[80] ^= 0x10;
    match c.load_table(&corrupted[..len], 0.3) {
        Ok(gains) => step_test(
            &mut out,
            "corrupted",
            &mut c,
            gains,
            format_args!(" accepted"),
        ),
        Err(e) => step_test(
            &mut out,
            "corrupted",
            &mut c,
            BASELINE,
            format_args!(" refused=\"{e}\""),
        ),
    }

    #[cfg(feature = "any-rule")]
    table_test(&mut out, "rule-table", &mut c, RULE_TABLE);

    let _ = writeln!(
        out,
        "size SupervisedPid={} PidConfig={} SupervisorConfig={}",
        core::mem::size_of::<Controller<'_>>(),
        core::mem::size_of::<PidConfig>(),
        core::mem::size_of::<SupervisorConfig>()
    );
    // The episode server's state as `src/bin/episode-server.rs` keeps it
    // (`scripts/firmware-footprint` reports it).
    let _ = writeln!(
        out,
        "size EpisodeServer={}",
        core::mem::size_of::<link_core::EpisodeServer<'_, supervisor_core::AnyRule, 256>>()
    );
    let _ = c.start_episode(BASELINE);
    let mut y = 0.0f32;
    for _ in 0..COUNTED_CALLS {
        let u = counted_update(&mut c, 7.5, y);
        y = 0.9 * y + 0.01 * u;
    }
    let _ = writeln!(out, "counted calls={COUNTED_CALLS} y={:#010x}", y.to_bits());
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::wfi();
    }
}
