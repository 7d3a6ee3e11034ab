//! `pidtune rules`: tuning rules for the loop's plant and their episode MSE.

use super::LoopArgs;
use crate::app::tuning_rules::{Rule, rules};
use crate::error::Result;
use crate::report;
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
    let definition = args.lp.resolve_to_analyse(&config)?;
    let scored = rules(&definition)?;
    if args.json {
        let by_name: BTreeMap<&str, Rule> = scored.into_iter().map(|r| (r.name, r)).collect();
        out!("{}", report::to_string(&by_name)?);
        return Ok(());
    }
    out!(
        "tuning rules for {} (episode MSE, case {} limits, no supervisor)",
        definition.describe(),
        definition.case.number()
    );
    let set = scored.iter().any(|r| r.robust.is_some());
    out!(
        "load IAE: after the step, a load of {} at the plant input (10 % of the output range); noise: RMS of u per unit RMS of noise on y",
        definition.load_step()
    );
    out!(
        "{:<24} {:>10} {:>10} {:>10} {:>10} {:>9} {:>8} {:>7}{}  robustness",
        "rule",
        "Kp",
        "τI (s)",
        "τD (s)",
        "MSE",
        "load IAE",
        "noise",
        "stable",
        if set { " on set" } else { "" }
    );
    let yes = |b: bool| if b { "yes" } else { "NO" };
    for rule in &scored {
        let name = rule.name;
        let Some(s) = &rule.scored else {
            out!(
                "{name:<24} no gains for this plant: {}",
                rule.error.as_deref().unwrap_or("")
            );
            continue;
        };
        let stable = rule.stable.unwrap_or(false);
        let robustness = match (&s.robustness, stable) {
            (Some(m), true) => m.describe(),
            _ => "unstable on the model: no margins".into(),
        };
        let on_set = match (&rule.robust, rule.stable_on_set) {
            (Some(r), Some(true)) => format!(" {:>6}", format!("Ms {:.2}", r.worst_ms)),
            (Some(_), _) => format!(" {:>6}", "NO"),
            _ => String::new(),
        };
        let figure =
            |v: Option<f64>, digits: usize| v.map_or("—".into(), |x| format!("{x:.digits$}"));
        out!(
            "{name:<24} {:>10.4} {:>10.3} {:>10.3} {:>10.4} {:>9} {:>8} {:>7}{on_set}  {robustness}",
            s.gains.kp(),
            s.gains.ti(),
            s.gains.td(),
            s.mse,
            figure(s.load_iae, 2),
            figure(s.noise_gain, 2),
            yes(stable)
        );
    }
    Ok(())
}
