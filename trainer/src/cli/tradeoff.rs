//! `pidtune tradeoff`: the constrained optimum for a sweep of `Ms` bounds,
//! beside SIMC PI and IMC PID tuned to the same `Ms`.

use super::LoopArgs;
use crate::app::tradeoff::{DEFAULT_SWEEP, RuleAtMs, SweptGains, check_sweep, tradeoff};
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
    let config = args.lp.config("default", Case::Two)?;
    let definition = args.lp.resolve(&config)?;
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
    let progress = super::tune::progress_bar(sweep.len() as u64, "Ms bounds");
    let report = tradeoff(&definition, &sweep, &out, || progress.inc(1))?;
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
        out!("Ms ≤ {}:", p.max_ms);
        match &p.tuned {
            Some(t) => {
                let g = t.scored.gains;
                out!(
                    "  tuned   [{:.3}, {:.3}, {:.3}]: {}{}",
                    g.kp(),
                    g.ti(),
                    g.td(),
                    show(t),
                    p.gain_over_rules_pct.map_or(String::new(), |pct| format!(
                        "; {pct:.1} % below the better rule"
                    ))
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
