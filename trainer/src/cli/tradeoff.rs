//! `pidtune tradeoff`: the constrained optimum for a sweep of `Ms` bounds,
//! beside SIMC PI and IMC PID tuned to the same `Ms`.

use super::LoopArgs;
use crate::app::tradeoff::{
    DEFAULT_SWEEP, RuleAtMs, SweptGains, check_sweep, check_weights, tradeoff,
};
use crate::error::Result;
use crate::report;
use sim::Case;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub(super) struct Args {
    #[command(flatten)]
    lp: LoopArgs,
    /// The Ms bounds to sweep, increasing, each above 1 (default 1.2,1.4,…,2.4).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    max_ms: Vec<f64>,
    /// The [objective] load weights to tune for, increasing (default 0: the step alone); each
    /// weight's optimum is scored on the step alone and a 10 % load step.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    load: Vec<f64>,
    /// Directory for tradeoff.json and tradeoff.png (default: runs/tradeoff).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print tradeoff.json on stdout.
    #[arg(long)]
    json: bool,
}

pub(super) fn run(args: &Args) -> Result<()> {
    let sweep = if args.max_ms.is_empty() {
        DEFAULT_SWEEP.to_vec()
    } else {
        args.max_ms.clone()
    };
    check_sweep(&sweep)?;
    let weights = if args.load.is_empty() {
        vec![0.0]
    } else {
        args.load.clone()
    };
    check_weights(&weights)?;
    let config = args.lp.config("default", Case::Two)?;
    let mut weighted = Vec::with_capacity(weights.len());
    for &weight in &weights {
        let mut weighed = config.clone();
        weighed.objective.load = Some(weight);
        weighted.push((weight, args.lp.resolve(&weighed)?));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs/tradeoff"));
    let _held = crate::app::RunDir::lock(&out)?;
    let (json_path, png_path) = (out.join("tradeoff.json"), out.join("tradeoff.png"));
    crate::fs::check_outputs(
        &[
            ("--out", json_path.as_path()),
            ("--out", png_path.as_path()),
        ],
        &args.lp.inputs(),
    )?;
    let progress = super::tune::progress_bar((sweep.len() * weights.len()) as u64, "Ms bounds");
    let report = tradeoff(&weighted, &sweep, &out, || progress.inc(1))?;
    progress.finish_and_clear();
    if args.json {
        out!("{}", report::to_string(&report)?);
        return Ok(());
    }
    out!("{}", report.choice);
    let show = |s: &SweptGains| {
        let ms = s
            .scored
            .robustness
            .map_or(f64::NAN, |r| r.margins.max_sensitivity);
        format!(
            "MSE {:.4}, load IAE {}, Ms {ms:.2}, overshoot {:.1} %, noise {}",
            s.scored.mse,
            s.scored
                .load_iae
                .map_or("—".to_string(), |v| format!("{v:.3}")),
            s.overshoot_pct,
            s.scored
                .noise_gain
                .map_or("—".to_string(), |v| format!("{v:.2}")),
        )
    };
    let rule = |r: &Option<RuleAtMs>| {
        r.as_ref().map_or("no τc reaches this Ms".to_string(), |r| {
            format!("τc {:.2} s: {}", r.tau_c, show(&r.swept))
        })
    };
    for p in &report.points {
        if weights.len() > 1 || p.load_weight > 0.0 {
            out!("load weight {}, Ms ≤ {}:", p.load_weight, p.max_ms);
        } else {
            out!("Ms ≤ {}:", p.max_ms);
        }
        match &p.tuned {
            Some(t) => {
                let g = t.scored.gains;
                out!(
                    "  tuned   [{:.3}, {:.3}, {:.3}]: {}{}",
                    g.kp(),
                    g.ti(),
                    g.td(),
                    show(t),
                    match (p.gain_over_rules_pct, p.load_gain_over_rules_pct) {
                        (Some(step), Some(load)) => format!(
                            "; against the better rule: step cost {:+.1} %, load IAE {:+.1} %",
                            -step, -load
                        ),
                        _ => String::new(),
                    }
                );
            }
            None => out!("  tuned   no gain set of the ranges meets the bound"),
        }
        out!("  SIMC PI {}", rule(&p.simc_pi));
        out!("  IMC PID {}", rule(&p.imc_pid));
    }
    out!(
        "wrote {}/tradeoff.json, {}/tradeoff.png in {:.1} s",
        out.display(),
        out.display(),
        report.wall_s
    );
    Ok(())
}
