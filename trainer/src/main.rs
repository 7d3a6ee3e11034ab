//! `pidtune`: simulate PID loops on the paper's plant, compare classical
//! tuning rules, map stability regions, train the stability-preserving DDPG
//! tuner and export gain tables.

fn main() -> std::process::ExitCode {
    trainer::cli::main()
}
