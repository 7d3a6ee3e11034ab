//! `device-tcp [--listen 127.0.0.1:4000] [--seed 1] [--table gains.bin]
//! [--absolute]`: the example heater, served over TCP for `pidtune tune
//! --loop tcp:…`; its own loop is a built-in cautious PI, or `--table`'s;
//! it reports °C above ambient, or absolute °C with `--absolute`.

use device_tcp::{Heater, HeaterSpec, MAX_SAMPLES, serve};
use std::net::TcpListener;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let listen = value("--listen").unwrap_or_else(|| "127.0.0.1:4000".into());
    let Ok(seed) = value("--seed").unwrap_or_else(|| "1".into()).parse::<u64>() else {
        eprintln!("error: --seed takes a whole number");
        return ExitCode::from(2);
    };
    // Its own loop: a table given, or the heater's built-in one.
    let (bytes, own) = match value("--table") {
        Some(table) => match std::fs::read(&table) {
            Ok(b) => (b, table),
            Err(e) => {
                eprintln!("error: {table}: {e}");
                return ExitCode::from(2);
            }
        },
        None => (
            HeaterSpec::LAB.own_table(MAX_SAMPLES as u32),
            "its built-in cautious PI".into(),
        ),
    };
    let listener = match TcpListener::bind(&listen) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: --listen {listen}: {e}");
            return ExitCode::from(2);
        }
    };
    eprintln!(
        "heater on tcp:{listen}, its own loop: {own}; a host's inside Δt 2 s, 0–100 %, setpoints 0–80 °C above ambient is adopted"
    );
    let heater = Heater::new(HeaterSpec::LAB, seed);
    let heater = if args.iter().any(|a| a == "--absolute") {
        heater.reporting_absolute()
    } else {
        heater
    };
    match serve(&listener, &bytes, heater, None) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
