//! An example device to copy: a nonlinear lab heater ([`Heater`]) served
//! over TCP by link-core's episode server, so that `pidtune tune --loop
//! tcp:HOST:PORT --config heater.toml` tunes it as it would a board on a
//! serial port (docs/WIRE.md, "What a device must do").
//!
//! What it shows:
//! - the device's own loop comes from a gain table it is given at start
//!   (`--table`, or the built-in [`HeaterSpec::own_table`]); a host's
//!   other loop is adopted over the link (protocol 3) when it lies inside
//!   the heater's envelope ([`HeaterSpec::envelope`]:
//!   its sample time, 0–100 % power, setpoints up to 80 °C) and its
//!   episodes fit the buffer ([`MAX_SAMPLES`]), so one build serves them all;
//! - `y` is reported as the deviation from rest in the loop file's units
//!   (°C above ambient), the output `u` in % of heater power;
//! - the server answers into a `Vec<u8>` (embedded-io's `alloc` feature)
//!   that is written to the socket after each read;
//! - the device is unpaced: each episode starts the heater from rest at
//!   once and runs as fast as it computes, with the sensor noise seeded, so a
//!   resumed run is bit for bit the uninterrupted one.
#![deny(missing_docs)]

mod heater;

pub use heater::{Heater, HeaterSpec};

use link_core::{EpisodeServer, LoopSettings, ServerConfig};
use pid_core::GainTableView;
use std::io::{Read, Write};
use std::net::TcpListener;
use supervisor_core::{AnyRule, SupervisorConfig};

/// The longest episode the device holds (samples of `y` and `u`).
pub const MAX_SAMPLES: usize = 1024;

/// The device's build id in its hello.
const BUILD_ID: u32 = 0x4845_4154; // "HEAT"

/// Why the device cannot serve.
#[derive(Debug)]
pub enum DeviceError {
    /// The table is refused by the core.
    Table(pid_core::TableError),
    /// The table states a controller or supervisor the core refuses.
    Config(String),
    /// The socket.
    Io(std::io::Error),
}

impl std::fmt::Display for DeviceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Table(e) => write!(f, "gain table: {e}"),
            Self::Config(e) => write!(f, "the table's loop: {e}"),
            Self::Io(e) => write!(f, "socket: {e}"),
        }
    }
}

impl std::error::Error for DeviceError {}

/// Serves `heater` on `listener`, one connection after another, for the
/// loop `table` states, until `connections` connections have ended (`None`:
/// for ever). Every connection starts with the device's hello.
///
/// # Errors
/// The table or its loop is refused, or the listener fails.
pub fn serve(
    listener: &TcpListener,
    table: &[u8],
    mut heater: Heater,
    connections: Option<usize>,
) -> Result<(), DeviceError> {
    let view = GainTableView::new(table).map_err(DeviceError::Table)?;
    let pid = view
        .pid_config()
        .map_err(|e| DeviceError::Config(e.to_string()))?;
    let supervisor =
        SupervisorConfig::from_table(&view).map_err(|e| DeviceError::Config(e.to_string()))?;
    let config = ServerConfig {
        pid: &pid,
        supervisor: &supervisor,
        settings: LoopSettings::of_table(&view),
        envelope: Some(heater.envelope()),
        build_id: BUILD_ID,
        boot_count: 1,
        idle_setpoint: 0.0,
        paced: false,
    };
    let mut server = EpisodeServer::<AnyRule, MAX_SAMPLES>::new(config)
        .map_err(|e| DeviceError::Config(format!("{e:?}")))?;
    for (served, stream) in (1..).zip(listener.incoming()) {
        let mut stream = stream.map_err(DeviceError::Io)?;
        // The host asks for the hello when it connects (docs/WIRE.md); a
        // board also says it unasked at boot, which a TCP device, started
        // before its host, has no one to say to.
        let (mut buffer, mut out) = ([0u8; 512], Vec::new());
        loop {
            let n = match stream.read(&mut buffer) {
                Ok(0) | Err(_) => break,
                Ok(n) => n,
            };
            out.clear();
            for &byte in &buffer[..n] {
                // A refused frame is answered with its reason: nothing to
                // do here but send what the server wrote.
                let _ = server.receive(byte, &mut heater, &mut out);
            }
            if stream.write_all(&out).is_err() {
                break;
            }
        }
        if connections.is_some_and(|n| served >= n) {
            return Ok(());
        }
    }
    Ok(())
}
