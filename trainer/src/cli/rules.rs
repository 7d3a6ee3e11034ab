//! `pidtune rules`: tuning rules for the loop's plant and their episode MSE.

use super::LoopArgs;
use crate::app::rules::rules;
use crate::error::Result;
use crate::json::{self, ScoredGains};
use sim::Case;
use std::collections::BTreeMap;

#[derive(clap::Args, Debug)]
pub(super) struct Args {
    #[command(flatten)]
    lp: LoopArgs,
    /// Print JSON: one {kp, ti, td, mse} per rule name.
    #[arg(long)]
    json: bool,
}

pub(super) fn run(args: &Args) -> Result<()> {
    let config = args.lp.config("default", Case::Two)?;
    let definition = args.lp.resolve(&config)?;
    let scored = rules(&definition)?;
    if args.json {
        let by_name: BTreeMap<&str, ScoredGains> = scored.into_iter().collect();
        out!("{}", json::to_string(&by_name)?);
        return Ok(());
    }
    out!(
        "tuning rules for {} (episode MSE, case {} limits, no supervisor)",
        definition.describe(),
        definition.case.number()
    );
    out!(
        "{:<24} {:>10} {:>10} {:>10} {:>10}  robustness",
        "rule",
        "Kp",
        "τI (s)",
        "τD (s)",
        "MSE"
    );
    for (name, s) in &scored {
        let robustness = s.margins.map_or(String::new(), |m| m.describe());
        out!(
            "{name:<24} {:>10.4} {:>10.3} {:>10.3} {:>10.4}  {robustness}",
            s.kp,
            s.ti,
            s.td,
            s.mse
        );
    }
    Ok(())
}
