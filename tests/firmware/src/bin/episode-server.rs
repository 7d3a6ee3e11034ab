//! The device side of a tuning run (docs/WIRE.md): an episode server on
//! UART0, the paper's plant stepping on the device as the stand-in process.
//! `pidtune tune --loop qemu` starts it under QEMU and tunes through it.
#![no_std]
#![no_main]

#[path = "../boot_count.rs"]
mod boot_count;
#[path = "../plant.rs"]
mod plant;
#[path = "../uart.rs"]
mod uart;

use cortex_m_rt::entry;
use link_core::{Envelope, EpisodeServer, LoopSettings, ServerConfig};
use panic_semihosting as _;
use pid_core::{GainTableView, PidConfig};
use sim::StandIn;
use supervisor_core::{AnyRule, SupervisorConfig};

/// The loop this device controls at boot, as a gain table states it: the
/// table `pidtune tune --seed 1` wrote for the paper's Case 2 loop. Every
/// table the host sends must state the same settings, or those of a loop
/// the host had it adopt inside its [`ENVELOPE`].
static LOOP_TABLE: &[u8] = include_bytes!("../../table.bin");

/// The firmware's build, from its sources (`build.rs`).
const BUILD_ID: u32 = match u32::from_str_radix(env!("FIRMWARE_BUILD_ID"), 16) {
    Ok(id) => id,
    Err(_) => panic!("build.rs writes a hexadecimal build id"),
};

/// The loops a host may have this board run instead of its own (protocol
/// 3): the stand-in plant's sample time, outputs within the paper's
/// actuator range, setpoints within ±100.
const ENVELOPE: Envelope = Envelope {
    sample_time: 1.0,
    limits: [-20.0, 100.0],
    setpoints: [-100.0, 100.0],
};

/// The longest episode the server holds.
const MAX_SAMPLES: usize = 256;

#[entry]
fn main() -> ! {
    let boot_count = boot_count::next();
    let Ok(table) = GainTableView::new(LOOP_TABLE) else {
        panic!("the loop's table is refused");
    };
    let Ok(pid) = PidConfig::new(table.limits(), table.sample_time()) else {
        panic!("the loop's table states an invalid controller");
    };
    let Ok(supervisor) = SupervisorConfig::from_table(&table) else {
        panic!("the loop's table states an invalid supervisor");
    };
    let config = ServerConfig {
        pid: &pid,
        supervisor: &supervisor,
        settings: LoopSettings::of_table(&table),
        envelope: Some(ENVELOPE),
        build_id: BUILD_ID,
        boot_count,
        idle_setpoint: 0.0,
        paced: false,
    };
    let Ok(mut server) = EpisodeServer::<AnyRule, MAX_SAMPLES>::new(config) else {
        panic!("the loop's episodes do not fit the server");
    };
    let mut uart = uart::Uart::take();
    let mut process = StandIn(plant::paper());
    let Ok(()) = server.announce(&mut uart);
    loop {
        match uart.read() {
            Some(byte) => {
                let Ok(_) = server.receive(byte, &mut process, &mut uart);
            }
            None => server.idle_sample(&mut process),
        }
    }
}
