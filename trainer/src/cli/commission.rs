//! `pidtune commission`: a loop file from nothing but a device (a bump
//! test or a relay on it, identified, its baseline verified with one
//! episode on it).

use crate::app::commission::{CommissionRequest, commission};
use crate::error::{Error, Result};
use crate::report;
use runners::LinkTiming;
use runners::link::RunnerSpec;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub(super) struct Args {
    /// The device: tcp:HOST:PORT, serial:PATH[@BAUD] or qemu[:IMAGE] (protocol 3, with an
    /// envelope that takes the loop it identifies: docs/WIRE.md).
    #[arg(long = "loop", value_name = "LOOP", value_parser = parse_loop)]
    loop_spec: RunnerSpec,
    /// The bump's size, in the device's output units (from --rest) [needed without --relay].
    #[arg(
        long = "step",
        value_name = "SIZE",
        allow_hyphen_values = true,
        required_unless_present = "relay"
    )]
    size: Option<f32>,
    /// The output at rest, before and after the bump.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    rest: f32,
    /// Samples of the bump [default: as many as the device holds].
    #[arg(long)]
    samples: Option<u32>,
    /// The device stops the bump, its output back at --rest, when y leaves LOW,HIGH.
    #[arg(long, value_name = "LOW,HIGH", value_parser = parse_band, allow_hyphen_values = true)]
    band: Option<[f32; 2]>,
    /// `[loop] setpoint` of the loop written [default: a tenth of y's range in the record].
    #[arg(long, allow_hyphen_values = true)]
    setpoint: Option<f64>,
    /// A relay (its last run's record beside --out, NAME.relay.csv): only the fits, and
    /// model-set members, that predict its Ku and Pu are written. After a --step, around the
    /// middle of its range; without one, around --rest + A, its hold there the bump identified.
    #[arg(long)]
    relay: bool,
    /// The relay's amplitude [default: half the bump's size; without --step, 10 % of the
    /// device's output range].
    #[arg(long, value_name = "A", requires = "relay")]
    relay_amplitude: Option<f32>,
    /// The loop file to write.
    #[arg(long)]
    out: PathBuf,
    /// The bump's record, CSV t,u,y [default: beside --out, NAME.bump.csv].
    #[arg(long)]
    record: Option<PathBuf>,
    /// Draw the record against every fit.
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
    /// Seconds of silence before a request to the device is sent again.
    #[arg(long, default_value_t = 2.0, value_name = "SECONDS")]
    link_timeout: f64,
    /// Sends of the request (and reconnections) before giving up.
    #[arg(long, default_value_t = 20, value_name = "N")]
    link_attempts: u32,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

fn parse_loop(text: &str) -> std::result::Result<RunnerSpec, String> {
    match RunnerSpec::parse(text) {
        Ok(RunnerSpec::Simulated | RunnerSpec::Plant(_)) => {
            Err("commission runs on a device: tcp:…, serial:… or qemu[:IMAGE]".into())
        }
        other => other.map_err(|e| e.to_string()),
    }
}

fn parse_band(text: &str) -> std::result::Result<[f32; 2], String> {
    let parts: Vec<&str> = text.split(',').collect();
    match parts[..] {
        [low, high] => match (low.trim().parse::<f32>(), high.trim().parse::<f32>()) {
            (Ok(low), Ok(high)) if low < high => Ok([low, high]),
            _ => Err("LOW,HIGH: two numbers, the lower first".into()),
        },
        _ => Err("LOW,HIGH: two numbers, the lower first".into()),
    }
}

pub(super) fn run(args: &Args) -> Result<()> {
    let beside = |kind: &str| -> Result<PathBuf> {
        let stem = args
            .out
            .file_stem()
            .ok_or_else(|| Error::invalid("--out names no file"))?
            .to_string_lossy()
            .into_owned();
        Ok(args.out.with_file_name(format!("{stem}.{kind}.csv")))
    };
    let record = match &args.record {
        Some(path) => path.clone(),
        None => beside("bump")?,
    };
    let relay_record = beside("relay")?;
    let request = CommissionRequest {
        size: args.size,
        rest: args.rest,
        samples: args.samples,
        band: args.band,
        setpoint: args.setpoint,
        relay: args.relay.then_some(args.relay_amplitude),
    };
    let timing = LinkTiming::from_flags(args.link_timeout, args.link_attempts)?;
    let r = commission(
        &args.loop_spec,
        timing,
        &request,
        &args.out,
        &record,
        &relay_record,
        args.plot.as_deref(),
    )?;
    if args.json {
        out!("{}", report::to_string(&r)?);
        return Ok(());
    }
    let bump = match (args.size, &r.relay) {
        (Some(size), _) => format!("a bump of {size} from {}", args.rest),
        (None, Some(relay)) => format!(
            "the relay's hold at u = {} from {} (a bump of {})",
            relay.bias,
            args.rest,
            relay.bias - args.rest
        ),
        (None, None) => String::new(),
    };
    out!(
        "the device at {}: Δt = {} s, u ∈ [{}, {}]; {bump} for {} samples, recorded in {} and identified",
        r.link,
        r.sample_time,
        r.u_limits[0],
        r.u_limits[1],
        r.bump_samples,
        record.display()
    );
    if let Some(relay) = &r.relay {
        out!(
            "a relay around u = {} ± {}, {} runs from rest with the switch's lead locking the phase to −180°, {} samples in all, the last run recorded in {}: Ku {:.4}, Pu {:.3} s",
            relay.bias,
            relay.amplitude,
            relay.runs,
            relay.samples,
            relay_record.display(),
            relay.measured.ku,
            relay.measured.pu
        );
    }
    super::identify::print_report(&r.identify, &args.out)?;
    out!(
        "next: pidtune tune --loop {} --config {} --tuner safe-bo",
        r.link,
        args.out.display()
    );
    Ok(())
}
