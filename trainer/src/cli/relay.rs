//! `pidtune relay`: the relay experiment on the loop's simulated
//! plant, its `Ku` and `Pu` beside the sampled loop's exact ones.

use super::LoopArgs;
use crate::app::relay::{RelayOn, RelayReport, RelaySettings, relay};
use crate::app::simulate::write_trajectory;
use crate::error::{Error, Result};
use crate::report;
use runners::LinkTiming;
use runners::link::RunnerSpec;
use sim::Case;
use std::path::PathBuf;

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
    /// An asymmetric relay: its runs switch between bias + (F ± 1)·amplitude, F within (-1, 1),
    /// around the operating point the bias holds.
    #[arg(
        long,
        value_name = "F",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    asymmetry: f32,
    /// Where the relay runs: on the loop's model (sim, the default), or on a device at
    /// tcp:HOST:PORT, serial:PATH[@BAUD] or qemu[:IMAGE] (protocol 6; docs/WIRE.md), whose
    /// loop must be the config's.
    #[arg(long = "loop", value_name = "LOOP", value_parser = parse_loop)]
    loop_spec: Option<RunnerSpec>,
    /// Seconds of silence before a request to the device is sent again.
    #[arg(long, default_value_t = 2.0, value_name = "SECONDS")]
    link_timeout: f64,
    /// Sends of the request (and reconnections) before giving up.
    #[arg(long, default_value_t = 20, value_name = "N")]
    link_attempts: u32,
    /// Write the last relay run's record (its last samples: the settled oscillation) as CSV t,u,y.
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

fn parse_loop(text: &str) -> std::result::Result<RunnerSpec, String> {
    match RunnerSpec::parse(text) {
        Ok(RunnerSpec::Plant(_)) => Err("the relay runs on the loop's model or a device".into()),
        other => other.map_err(|e| e.to_string()),
    }
}

pub(super) fn run(args: &Args) -> Result<()> {
    let inputs = args.lp.inputs();
    let outputs: Vec<(&str, &std::path::Path)> = args
        .record
        .iter()
        .map(|r| ("--record", r.as_path()))
        .collect();
    crate::fs::check_outputs(&outputs, &inputs)?;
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
        asymmetry: args.asymmetry,
    };
    let on = match &args.loop_spec {
        None | Some(RunnerSpec::Simulated) => RelayOn::Model,
        Some(_) if args.noise_std.is_some() => {
            return Err(Error::invalid(
                "--noise-std is the simulator's measurement noise; a device's measurements carry their own",
            ));
        }
        Some(spec) => RelayOn::Device(
            spec.clone(),
            LinkTiming::from_flags(args.link_timeout, args.link_attempts)?,
        ),
    };
    let (r, y, u) = relay(&definition, &settings, &on)?;
    if let Some(path) = &args.record {
        write_trajectory(path, &y, &u, definition.setup.sample_time)?;
    }
    if args.json {
        out!("{}", report::to_string(&r)?);
        return Ok(());
    }
    print(&r, &definition)
}

fn print(r: &RelayReport, definition: &loop_file::LoopDefinition) -> Result<()> {
    out!("{}", definition.describe());
    out!("measured on {}", r.plant);
    if r.plant.contains("device") {
        out!("{}", r.chosen);
    } else {
        out!("{}; noise σ = {} (seed {})", r.chosen, r.noise_std, r.seed);
    }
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
                "its last oscillation: phase {:.1}° with the switch {:.2} samples ahead, {} runs from rest measured; y ±{:.4} around {:.4}, hysteresis {:.4}",
                m.phase_deg,
                m.lead,
                m.trials,
                m.amplitude,
                m.centre,
                m.hysteresis
            );
            out!(
                "apparent dead time {:.3} s: from each switch of the last oscillation to y's turn (the model's dead time: {:.3} s; a higher order turns later)",
                m.dead_time,
                r.model_dead_time
            );
        }
        (None, Some(why)) => out!("relay stopped after {} samples: {why}", r.samples),
        (None, None) => {}
    }
    Ok(())
}
