//! `pidtune simulate`: one step test.

use super::{LoopArgs, override_limits};
use crate::app::simulate::{SimulateReport, simulate};
use crate::error::{Error, Result};
use crate::report;
use pid_core::Gains;
use sim::Case;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub(super) struct Args {
    #[command(flatten)]
    lp: LoopArgs,
    /// Proportional gain Kp (default: the loop's baseline).
    #[arg(long, allow_hyphen_values = true)]
    kp: Option<f32>,
    /// Integral time τI in seconds (0 = no integral action).
    #[arg(long, allow_hyphen_values = true)]
    ti: Option<f32>,
    /// Derivative time τD in seconds.
    #[arg(long, allow_hyphen_values = true)]
    td: Option<f32>,
    /// Lower output limit.
    #[arg(long, allow_hyphen_values = true)]
    u_min: Option<f32>,
    /// Upper output limit.
    #[arg(long, allow_hyphen_values = true)]
    u_max: Option<f32>,
    /// Setpoint of the step test.
    #[arg(long, allow_hyphen_values = true)]
    setpoint: Option<f32>,
    /// Episode length T in samples.
    #[arg(long)]
    samples: Option<u32>,
    /// Run the supervisor (switch to the baseline when RR > λ·R_bmk); off without this flag.
    #[arg(long)]
    supervisor: bool,
    /// Benchmark R_bmk (MSE scale), or "auto" for the baseline episode's MSE.
    #[arg(long, allow_hyphen_values = true)]
    r_bmk: Option<String>,
    /// Scale λ ≥ 1 of the switch threshold.
    #[arg(long, allow_hyphen_values = true)]
    lambda: Option<f32>,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
    /// Write the episode as CSV t,u,y (what `pidtune identify` reads).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Also draw y and u into this PNG file, and the loop's Bode and Nyquist plots into
    /// its sibling <name>-frequency.png.
    #[arg(long)]
    plot: Option<PathBuf>,
}

pub(super) fn run(args: &Args) -> Result<()> {
    let frequency = args
        .plot
        .as_deref()
        .map(crate::app::simulate::frequency_path);
    let mut outputs = Vec::new();
    if let Some(path) = &args.record {
        outputs.push(("--record", path.as_path()));
    }
    if let (Some(plot), Some(frequency)) = (&args.plot, &frequency) {
        outputs.push(("--plot", plot.as_path()));
        outputs.push(("--plot's frequency figure", frequency.as_path()));
    }
    let inputs = args.lp.inputs();
    crate::fs::check_outputs(&outputs, &inputs)?;
    // A loop file's default is Case 2 (its three [ranges]); the paper's
    // loop keeps its documented Case 1 limits, u in [0, 100].
    let default_case = if args.lp.config.is_some() {
        Case::Two
    } else {
        Case::One
    };
    let mut config = args.lp.config("default", default_case)?;
    override_limits(&mut config, args.u_min, args.u_max)?;
    let keys = &mut config.control;
    keys.setpoint = args.setpoint.or(keys.setpoint);
    keys.samples = args.samples.or(keys.samples);
    let supervisor = &mut config.supervisor;
    supervisor.enabled = Some(args.supervisor);
    supervisor.lambda = args.lambda.or(supervisor.lambda);
    match args.r_bmk.as_deref() {
        None => {}
        Some("auto") => {
            supervisor.r_bmk = None;
            supervisor.r_bmk_factor = Some(1.0);
        }
        Some(text) => {
            supervisor.r_bmk_factor = None;
            supervisor.r_bmk = Some(text.parse().map_err(|_| {
                Error::invalid(format!("--r-bmk: '{text}' is neither a number nor 'auto'"))
            })?);
        }
    }
    let definition = args.lp.resolve_to_analyse(&config)?;
    let baseline = definition.setup.baseline;
    let gains = Gains::new(
        args.kp.unwrap_or(baseline.kp()),
        args.ti.unwrap_or(baseline.ti()),
        args.td.unwrap_or(baseline.td()),
    )?;
    let report = simulate(
        &definition,
        gains,
        args.plot.as_deref(),
        config.control.rest,
    )?;
    if let Some(path) = &args.record {
        crate::app::simulate::write_record(path, &report, definition.setup.sample_time)?;
    }
    if args.json {
        out!("{}", report::to_string(&report)?);
    } else {
        out!("{}", definition.describe());
        print_summary(&report)?;
    }
    Ok(())
}

/// Relative difference between the device's running reward and the exact
/// MSE above which `simulate` says so: ten times the paper episode's worst case.
const ROUNDING_NOTE: f64 = 1e-4;

fn print_summary(r: &SimulateReport) -> Result<()> {
    let m = &r.metrics;
    let opt = |v: Option<f64>| v.map_or("—".to_string(), |t| format!("{t:.1} s"));
    let verdict = |unstable: bool| if unstable { "unstable" } else { "stable" };
    out!(
        "gains Kp {} τI {} τD {}  →  MSE {:.4} (reward {:.4}), ISE {:.2}, IAE {:.2}",
        r.explored.kp(),
        r.explored.ti(),
        r.explored.td(),
        m.mse,
        -m.mse,
        m.ise,
        m.iae
    );
    let device_error = (f64::from(m.mse) - r.mse_exact) / r.mse_exact;
    if device_error.abs() > ROUNDING_NOTE {
        out!(
            "note: the device's f32 running reward is {:+.3} % off the exact MSE {:.6} \
             (rounding over a long episode, SEMANTICS §5)",
            100.0 * device_error,
            r.mse_exact
        );
    }
    out!(
        "overshoot {:.1} %, rise time {}, settling time (2 %) {}, peak |u| {:.2}",
        m.overshoot_pct,
        opt(m.rise_time),
        opt(m.settling_time),
        m.peak_abs_u
    );
    out!(
        "spectral radius {:.4} ({}), paper's rule (MSE > {} with overshoot): {}",
        r.spectral_radius,
        verdict(r.exact_unstable),
        r.r_bmk,
        verdict(r.heuristic_unstable)
    );
    out!("robustness: {}", r.margins.describe());
    if let (Some(load), Some(noise)) = (r.load_iae, r.noise_gain) {
        out!(
            "all day: load-step IAE {load:.3} (10 % of the output range at the plant input), noise gain {noise:.3} (RMS u per RMS noise on y)"
        );
    }
    if let Some(robust) = &r.robust {
        out!("robustness {}", robust.describe());
    }
    match r.switched_at {
        Some(n) => out!(
            "supervisor ({} rule) switched to the baseline at sample {n} (RR {:.3}; R_bmk {:.3})",
            r.rule,
            r.reward_at_switch.unwrap_or(f32::NAN),
            r.r_bmk
        ),
        None if r.supervised => out!(
            "supervisor ({} rule): no switch (R_bmk {:.3})",
            r.rule,
            r.r_bmk
        ),
        None => out!("supervisor: off"),
    }
    Ok(())
}
