//! `device-tcp --table gains.bin [--listen 127.0.0.1:4000] [--seed 1]`: the
//! example heater, served over TCP for `pidtune tune --loop tcp:…`.

use device_tcp::{Heater, HeaterSpec, serve};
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
    let Some(table) = value("--table") else {
        eprintln!("usage: device-tcp --table gains.bin [--listen 127.0.0.1:4000] [--seed 1]");
        return ExitCode::from(2);
    };
    let listen = value("--listen").unwrap_or_else(|| "127.0.0.1:4000".into());
    let Ok(seed) = value("--seed").unwrap_or_else(|| "1".into()).parse::<u64>() else {
        eprintln!("error: --seed takes a whole number");
        return ExitCode::from(2);
    };
    let bytes = match std::fs::read(&table) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: {table}: {e}");
            return ExitCode::from(2);
        }
    };
    let listener = match TcpListener::bind(&listen) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: --listen {listen}: {e}");
            return ExitCode::from(2);
        }
    };
    eprintln!("heater on tcp:{listen}, the loop of {table}");
    match serve(&listener, &bytes, Heater::new(HeaterSpec::LAB, seed), None) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
