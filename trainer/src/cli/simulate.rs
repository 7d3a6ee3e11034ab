//! `pidtune simulate`: one step test.

use super::paper_setup;
use crate::json::{self, GainsJson};
use crate::plot::{Trace, response_figure};
use pid_core::{Gains, OutputLimits};
use plotters::style::RGBColor;
use serde::Serialize;
use sim::stability::ClosedLoop;
use sim::{Benchmark, Case, Simulator, StepTest};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Proportional gain Kp.
    #[arg(long, allow_hyphen_values = true)]
    kp: f32,
    /// Integral time τI in seconds (0 = no integral action).
    #[arg(long, allow_hyphen_values = true)]
    ti: f32,
    /// Derivative time τD in seconds.
    #[arg(long, allow_hyphen_values = true)]
    td: f32,
    /// Lower output limit.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    u_min: f32,
    /// Upper output limit.
    #[arg(long, default_value_t = 100.0, allow_hyphen_values = true)]
    u_max: f32,
    /// Plant gain K of 0.3·e^(−10s)/(25s²+10s+1).
    #[arg(long, default_value_t = 0.3, allow_hyphen_values = true)]
    plant_gain: f64,
    /// Setpoint of the step test.
    #[arg(long, default_value_t = 7.5, allow_hyphen_values = true)]
    setpoint: f32,
    /// Episode length T in samples.
    #[arg(long, default_value_t = 200)]
    samples: u32,
    /// Run the paper's supervisor (switch to the baseline when RR > λ·R_bmk).
    #[arg(long)]
    supervisor: bool,
    /// Benchmark R_bmk (MSE scale), or "auto" for the baseline episode's MSE.
    #[arg(long, default_value = "15")]
    r_bmk: String,
    /// Scale λ ≥ 1 of the switch threshold.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    lambda: f32,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
    /// Also draw y and u into this PNG file.
    #[arg(long)]
    plot: Option<PathBuf>,
}

#[derive(Serialize)]
struct Report {
    mse: f32,
    ise: f64,
    iae: f64,
    overshoot_pct: f64,
    settling_time: Option<f64>,
    rise_time: Option<f64>,
    peak_abs_u: f32,
    max_y: f32,
    supervised: bool,
    r_bmk: f32,
    switched_at: Option<u32>,
    reward_at_switch: Option<f32>,
    explored: GainsJson,
    implemented: GainsJson,
    spectral_radius: f64,
    exact_unstable: bool,
    heuristic_unstable: bool,
    y: Vec<f32>,
    u: Vec<f32>,
}

pub fn run(args: &Args) -> Result<(), String> {
    let gains = Gains::new(args.kp, args.ti, args.td).map_err(|e| format!("gains: {e}"))?;
    let limits = OutputLimits::new(args.u_min, args.u_max).map_err(|e| format!("limits: {e}"))?;
    let benchmark = match args.r_bmk.as_str() {
        "auto" => Benchmark::Auto,
        text => Benchmark::Fixed(
            text.parse()
                .map_err(|_| format!("--r-bmk: '{text}' is neither a number nor 'auto'"))?,
        ),
    };
    let setup = sim::LoopSetup {
        limits,
        test: StepTest {
            setpoint: args.setpoint,
            samples: args.samples,
        },
        benchmark,
        lambda: args.lambda,
        supervised: args.supervisor,
        ..paper_setup(Case::Two, args.plant_gain)?
    };
    if !args.setpoint.is_finite() {
        return Err("--setpoint must be a finite number".into());
    }
    if args.samples == 0 {
        return Err("--samples must be at least 1".into());
    }
    let mut sim = Simulator::new(setup).map_err(|e| e.to_string())?;
    let episode = sim.episode(gains);
    let closed_loop = ClosedLoop::new(sim.discrete_model());
    let spectral_radius = closed_loop.spectral_radius(gains);
    let m = episode.metrics;
    let report = Report {
        mse: m.mse,
        ise: m.ise,
        iae: m.iae,
        overshoot_pct: m.overshoot_pct,
        settling_time: m.settling_time,
        rise_time: m.rise_time,
        peak_abs_u: m.peak_abs_u,
        max_y: m.max_y,
        supervised: args.supervisor,
        r_bmk: sim.benchmark_mse(),
        switched_at: episode.record.switched_at,
        reward_at_switch: episode.record.reward_at_switch,
        explored: episode.explored.into(),
        implemented: episode.implemented.into(),
        spectral_radius,
        exact_unstable: spectral_radius >= 1.0,
        heuristic_unstable: m.heuristic_unstable(args.setpoint),
        y: episode.y.clone(),
        u: episode.u.clone(),
    };
    if let Some(path) = &args.plot {
        let marks: Vec<(usize, RGBColor)> = episode
            .record
            .switched_at
            .map(|n| (n as usize, RGBColor(148, 103, 189)))
            .into_iter()
            .collect();
        let title = format!(
            "Step response, Kp = {}, τI = {} s, τD = {} s (MSE {:.3})",
            args.kp, args.ti, args.td, m.mse
        );
        let trace = Trace {
            label: "PID".into(),
            y: &episode.y,
            u: &episode.u,
            color: RGBColor(31, 119, 180),
        };
        response_figure(
            path,
            &title,
            &[trace],
            args.setpoint,
            sim.setup().sample_time,
            &marks,
        )?;
    }
    if args.json {
        println!("{}", json::to_string(&report)?);
    } else {
        print_summary(&report);
    }
    Ok(())
}

fn print_summary(r: &Report) {
    let opt = |v: Option<f64>| v.map_or("—".to_string(), |t| format!("{t:.0} s"));
    println!(
        "gains Kp {} τI {} τD {}  →  MSE {:.4} (reward {:.4}), ISE {:.2}, IAE {:.2}",
        r.explored.kp, r.explored.ti, r.explored.td, r.mse, -r.mse, r.ise, r.iae
    );
    println!(
        "overshoot {:.1} %, rise time {}, settling time (2 %) {}, peak |u| {:.2}",
        r.overshoot_pct,
        opt(r.rise_time),
        opt(r.settling_time),
        r.peak_abs_u
    );
    println!(
        "spectral radius {:.4} ({}), paper's rule: {}",
        r.spectral_radius,
        if r.exact_unstable {
            "unstable"
        } else {
            "stable"
        },
        if r.heuristic_unstable {
            "unstable"
        } else {
            "stable"
        }
    );
    match r.switched_at {
        Some(n) => println!(
            "supervisor switched to the baseline at sample {n} (RR {:.3} > {:.3})",
            r.reward_at_switch.unwrap_or(f32::NAN),
            r.r_bmk
        ),
        None if r.supervised => println!("supervisor: no switch (R_bmk {:.3})", r.r_bmk),
        None => println!("supervisor: off"),
    }
}
