//! `pidtune rules`: the classical tuning rules and their episode MSE.

use super::{paper_setup, parse_case};
use crate::json::{self, ScoredGains};
use sim::{Simulator, Sopdt, classical_rules};
use std::collections::BTreeMap;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Case whose output limits the episodes use (1: [0, 100], 2: [−20, 100]).
    #[arg(long, default_value = "2", value_parser = parse_case)]
    case: sim::Case,
    /// Plant gain K.
    #[arg(long, default_value_t = 0.3, allow_hyphen_values = true)]
    plant_gain: f64,
    /// Print JSON: {imc_pid, imc_mac, closed_loop_specified, ziegler_nichols, simc}.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &Args) -> Result<(), String> {
    let plant = Sopdt {
        gain: args.plant_gain,
        ..Sopdt::PAPER
    };
    let rules = classical_rules(&plant).map_err(|e| format!("rule gives invalid gains: {e}"))?;
    let setup = paper_setup(args.case, args.plant_gain)?;
    let mut sim = Simulator::new(setup).map_err(|e| e.to_string())?;
    let scored: BTreeMap<&str, ScoredGains> = rules
        .iter()
        .map(|&(name, gains)| {
            (
                name,
                ScoredGains::new(gains, sim.unsupervised_outcome(gains).mse()),
            )
        })
        .collect();
    if args.json {
        println!("{}", json::to_string(&scored)?);
    } else {
        println!(
            "classical rules for K = {}, τ = 5 s, θ = 10 s (episode MSE, case {} limits, no supervisor)",
            args.plant_gain,
            args.case.number()
        );
        println!(
            "{:<24} {:>8} {:>8} {:>8} {:>10}",
            "rule", "Kp", "τI (s)", "τD (s)", "MSE"
        );
        for (name, _) in &rules {
            let s = scored[name];
            println!(
                "{name:<24} {:>8.3} {:>8.3} {:>8.3} {:>10.4}",
                s.kp, s.ti, s.td, s.mse
            );
        }
    }
    Ok(())
}
