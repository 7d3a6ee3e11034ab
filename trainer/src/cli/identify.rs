//! `pidtune identify`: fit plant models to a step-test record and write the
//! loop file of the best.

use crate::app::identify::{
    Column, Columns, IdentifyReport, IdentifyRequest, UltimatePoint, identify,
};
use crate::error::{Error, Result};
use crate::report;
use sim::identify::Structure;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub(super) struct Args {
    /// The record: a header, then rows with columns of time (s), input and output; `,`, `;` or
    /// tab separated, other columns ignored (docs/LOOP.md).
    record: PathBuf,
    /// The time column: its header name or its number from 1.
    #[arg(long = "t", value_name = "COL", default_value = "t")]
    t_column: Column,
    /// The input column: its header name or its number from 1.
    #[arg(long = "u", value_name = "COL", default_value = "u")]
    u_column: Column,
    /// The output column: its header name or its number from 1.
    #[arg(long = "y", value_name = "COL", default_value = "y")]
    y_column: Column,
    /// The model to write: fopdt, sopdt (real lags), integrating, oscillatory (an SOPDT
    /// with ω and ζ < 1) or sopdt-zero (an SOPDT with a zero: an inverse response) (default:
    /// the least AIC among the fits whose every parameter the record identifies).
    #[arg(long, value_parser = ["fopdt", "sopdt", "integrating", "oscillatory", "sopdt-zero"])]
    model: Option<String>,
    /// Write [plant] alone, without the model set (the fit's confidence region and the other
    /// plausible fits as [[plant.alternatives]]): gains tuned on the file then meet the
    /// robustness constraint on that one model only.
    #[arg(long)]
    no_model_set: bool,
    /// The loop file to write (default: the record's name with .loop.toml); refused when it
    /// exists, unless --replace.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the loop file --out names when it exists.
    #[arg(long)]
    replace: bool,
    /// Also draw the record against every fit into this PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// The input before the record (default: 0 when u never changes in the record, its step
    /// at the first row; u of the first row when the record starts steady; else 0).
    #[arg(long, allow_hyphen_values = true)]
    u_rest: Option<f64>,
    /// [loop] setpoint of the written file, from rest (default: a tenth of the output's range
    /// in the record, the way it moved).
    #[arg(long, allow_hyphen_values = true)]
    setpoint: Option<f64>,
    /// [loop] u_limits as LO,HI in deviation from the rest (default: the range the input
    /// covered in the record, its rest included).
    #[arg(long, value_parser = parse_limits, allow_hyphen_values = true)]
    u_limits: Option<[f64; 2]>,
    /// A relay's ultimate point on the same plant, KU,PU (PU in s; `pidtune relay --loop …`
    /// measures it): only the fits, and model-set members, that predict it within 25 % and
    /// 15 % are written.
    #[arg(long, value_name = "KU,PU", value_parser = parse_ultimate)]
    ultimate: Option<UltimatePoint>,
    /// [loop] samples of the written file (default: derived from the fitted plant).
    #[arg(long)]
    samples: Option<u32>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

fn parse_ultimate(s: &str) -> std::result::Result<UltimatePoint, String> {
    let parts: Vec<&str> = s.split(',').collect();
    match parts[..] {
        [ku, pu] => match (ku.trim().parse::<f64>(), pu.trim().parse::<f64>()) {
            (Ok(ku), Ok(pu)) if ku.is_finite() && pu.is_finite() && ku > 0.0 && pu > 0.0 => {
                Ok(UltimatePoint { ku, pu })
            }
            _ => Err("KU,PU: two numbers above 0".into()),
        },
        _ => Err("KU,PU: two numbers above 0".into()),
    }
}

fn parse_limits(s: &str) -> std::result::Result<[f64; 2], String> {
    let (lo, hi) = s
        .split_once(',')
        .ok_or_else(|| format!("'{s}' is not LO,HI"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<f64>()
            .map_err(|_| format!("'{v}' in '{s}' is not a number"))
    };
    Ok([parse(lo)?, parse(hi)?])
}

/// The flags' own limits, the loop file's (`loop-file`'s `MAX_SETPOINT`,
/// `MIN_SAMPLES..=MAX_SAMPLES`, finite f32 limits): checked before the
/// record is read, so no flag can make `identify` write a loop file the
/// other commands refuse.
fn check_flags(args: &Args) -> Result<()> {
    let max_setpoint = f64::from(loop_file::MAX_SETPOINT);
    if let Some(s) = args
        .setpoint
        .filter(|s| !(s.is_finite() && *s != 0.0 && s.abs() <= max_setpoint))
    {
        return Err(Error::invalid(format!(
            "--setpoint {} must be a number within ±{:e}, not 0",
            loop_file::shown(s),
            loop_file::MAX_SETPOINT
        )));
    }
    if let Some(n) = args
        .samples
        .filter(|n| !(loop_file::MIN_SAMPLES..=loop_file::MAX_SAMPLES).contains(n))
    {
        return Err(Error::invalid(format!(
            "--samples {n} must lie in {}..={}",
            loop_file::MIN_SAMPLES,
            loop_file::MAX_SAMPLES
        )));
    }
    if let Some([lo, hi]) = args.u_limits {
        let limit = f64::from(f32::MAX);
        if !(lo.abs() <= limit && hi.abs() <= limit) {
            return Err(Error::invalid(format!(
                "--u-limits {},{}: each must be a number within ±{:e} (an f32, as the controller holds it)",
                loop_file::shown(lo),
                loop_file::shown(hi),
                f32::MAX
            )));
        }
        if lo >= hi {
            return Err(Error::invalid(format!(
                "--u-limits {},{}: the lower limit must be below the upper",
                loop_file::shown(lo),
                loop_file::shown(hi)
            )));
        }
    }
    Ok(())
}

pub(super) fn run(args: &Args) -> Result<()> {
    check_flags(args)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.record.with_extension("loop.toml"));
    if out.exists() && !args.replace {
        return Err(Error::invalid(format!(
            "--out {} exists: choose another path, or --replace to overwrite it",
            out.display()
        )));
    }
    let mut outputs = vec![("--out", out.as_path())];
    if let Some(plot) = &args.plot {
        outputs.push(("--plot", plot.as_path()));
    }
    crate::fs::check_outputs(&outputs, &[("the record", args.record.as_path())])?;
    // clap took only the structures' names.
    let model = args.model.as_deref().and_then(Structure::from_name);
    let request = IdentifyRequest {
        columns: Columns {
            t: args.t_column.clone(),
            u: args.u_column.clone(),
            y: args.y_column.clone(),
        },
        model,
        no_model_set: args.no_model_set,
        u_rest: args.u_rest,
        setpoint: args.setpoint,
        u_limits: args.u_limits,
        max_samples: None,
        samples: args.samples,
        ultimate: args.ultimate,
    };
    let report = identify(&args.record, &request, &out, args.plot.as_deref())?;
    if args.json {
        out!("{}", report::to_string(&report)?);
    } else {
        print_report(&report, &out)?;
    }
    Ok(())
}

pub(super) fn print_report(r: &IdentifyReport, out: &std::path::Path) -> Result<()> {
    out!(
        "{} samples at Δt = {} s, from rest at u = {}, y = {} (the first row's y: {})",
        r.samples,
        r.sample_time,
        r.u_rest,
        r.y_rest,
        r.y_first_row
    );
    out!(
        "{:<12} {:>10} {:>30} {:>10} {:>8} {:>10}  ± (relative std errors of K, τ…, θ; not identified)",
        "model",
        "K",
        "τ (s)",
        "θ (s)",
        "NRMSE",
        "AIC"
    );
    for f in &r.fits {
        let taus: Vec<String> = match f.time_constants.as_slice() {
            &[period, zeta] if f.kind == "oscillatory" => {
                vec![format!("1/ω {period:.4}"), format!("ζ {zeta:.3}")]
            }
            &[t1, t2, beta] if f.kind == "sopdt-zero" => {
                vec![
                    format!("{t1:.4}"),
                    format!("{t2:.4}"),
                    format!("β {beta:.4}"),
                ]
            }
            taus => taus.iter().map(|t| format!("{t:.4}")).collect(),
        };
        let errors: Vec<String> = f
            .relative_std_errors
            .iter()
            .map(|e| format!("{:.1} %", 100.0 * e))
            .collect();
        out!(
            "{:<12} {:>10.4} {:>30} {:>10.4} {:>8.4} {:>10.1}  {}{}",
            f.kind,
            f.gain,
            taus.join(", "),
            f.dead_time,
            f.nrmse,
            f.aic,
            errors.join(", "),
            if f.not_identified.is_empty() {
                String::new()
            } else {
                format!("; not identified: {}", f.not_identified.join(", "))
            }
        );
    }
    for choice in &r.choices {
        out!("chose: {choice}");
    }
    out!("wrote {} ({})", out.display(), r.chosen);
    Ok(())
}
