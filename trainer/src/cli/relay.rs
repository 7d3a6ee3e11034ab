//! `pidtune relay`: the device's relay experiment on the loop's simulated
//! plant, its `Ku` and `Pu` beside the sampled loop's exact ones.

use super::LoopArgs;
use crate::app::relay::{RelayReport, RelaySettings, relay};
use crate::error::Result;
use crate::report;
use sim::Case;

#[derive(clap::Args, Debug)]
pub(super) struct Args {
    #[command(flatten)]
    lp: LoopArgs,
    /// The relay's amplitude in output units [default: 10 % of the output range, less where
    /// the limits are nearer].
    #[arg(long, allow_hyphen_values = true)]
    amplitude: Option<f32>,
    /// Standard deviation of Gaussian measurement noise, in the units of y [default: the loop
    /// file's noise_std, else 0].
    #[arg(long, allow_hyphen_values = true)]
    noise_std: Option<f32>,
    /// Seed of the noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// A fixed hysteresis in the units of y [default: 3 noise deviations, measured before
    /// the relay starts].
    #[arg(long, allow_hyphen_values = true)]
    hysteresis: Option<f32>,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

pub(super) fn run(args: &Args) -> Result<()> {
    let config = args.lp.config("default", Case::Two)?;
    let definition = args.lp.resolve(&config)?;
    let settings = RelaySettings {
        amplitude: args.amplitude,
        noise_std: args
            .noise_std
            .or(definition.setup.noise.map(|n| n.std_dev))
            .unwrap_or(0.0),
        seed: args.seed,
        hysteresis: args.hysteresis,
    };
    let r = relay(&definition, &settings)?;
    if args.json {
        out!("{}", report::to_string(&r)?);
        return Ok(());
    }
    print(&r, &definition)
}

fn print(r: &RelayReport, definition: &loop_file::LoopDefinition) -> Result<()> {
    out!("{}", definition.describe());
    out!("{}; noise σ = {} (seed {})", r.chosen, r.noise_std, r.seed);
    let percent = |v: Option<f64>| v.map_or(String::new(), |p| format!(", {p:+.2} %"));
    match (&r.measured, r.aborted) {
        (Some(m), _) => {
            let (exact_ku, exact_pu) = r.exact.map_or(("none".into(), "none".into()), |e| {
                (format!("{:.4}", e.ku), format!("{:.3} s", e.pu))
            });
            out!(
                "relay: Ku {:.4} (exact {exact_ku}{}), Pu {:.3} s (exact {exact_pu}{}) after {} samples",
                m.ku,
                percent(r.ku_error_pct),
                m.pu,
                percent(r.pu_error_pct),
                r.samples
            );
            out!(
                "its last oscillation: phase {:.1}° with the switch {:.2} samples ahead, {} oscillations measured; y ±{:.4} around {:.4}, hysteresis {:.4}",
                m.phase_deg,
                m.lead,
                m.trials,
                m.amplitude,
                m.centre,
                m.hysteresis
            );
        }
        (None, Some(why)) => out!("relay stopped after {} samples: {why}", r.samples),
        (None, None) => {}
    }
    Ok(())
}
