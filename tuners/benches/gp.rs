//! The Gaussian process of the safe-bo tuner against the `friedrich` crate
//! on the surface the tuner learns: the paper loop's (Case 2) log episode
//! cost over the normalised gains. For each training size: the median time
//! to fit the hyperparameters and condition, the time to predict the
//! tuner's candidate set, and the error of the predictions at held-out
//! points. Prints a Markdown table (docs/BENCHMARKS.md, "Gaussian process").
//!
//! `cargo bench -p tuners --bench gp`

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use sim::{Case, LoopSetup, Simulator};
use std::time::Instant;
use tuners::gp::{GaussianProcess, Hyperparameters};
use tuners::{SAFE_BO_PRIORS, action_to_gains};

const HELD_OUT: usize = 500;
const CANDIDATES: usize = 1312;
const REPEATS: usize = 7;

/// The median time (ms) of `REPEATS` calls of `f`, and its last result.
fn timed<T>(mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = Vec::with_capacity(REPEATS);
    let mut last = None;
    for _ in 0..REPEATS {
        let start = Instant::now();
        last = Some(std::hint::black_box(f()));
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    (times[REPEATS / 2], last.unwrap())
}

/// Points of the cube and the loop's log cost there (ln of the MSE over the
/// baseline's).
fn sample(sim: &mut Simulator, rng: &mut Pcg64Mcg, n: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
    let baseline = f64::from(sim.outcome(sim::paper_baseline()).mse());
    let xs: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..3).map(|_| rng.random::<f64>()).collect())
        .collect();
    let ys = xs
        .iter()
        .map(|x| {
            let action: Vec<f64> = x.iter().map(|v| 2.0 * v - 1.0).collect();
            let gains = action_to_gains(Case::Two, &sim::PAPER_RANGES, &action).unwrap();
            (f64::from(sim.outcome(gains).mse()) / baseline)
                .ln()
                .min(3.0)
        })
        .collect();
    (xs, ys)
}

fn rmse(predicted: &[f64], truth: &[f64]) -> f64 {
    let sum: f64 = predicted
        .iter()
        .zip(truth)
        .map(|(p, t)| (p - t).powi(2))
        .sum();
    (sum / truth.len() as f64).sqrt()
}

fn main() {
    let mut sim = Simulator::new(LoopSetup::paper(Case::Two)).unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    let (test_x, test_y) = sample(&mut sim, &mut rng, HELD_OUT);
    let candidates: Vec<Vec<f64>> = (0..CANDIDATES)
        .map(|_| (0..3).map(|_| rng.random::<f64>()).collect())
        .collect();
    println!(
        "| points | own: fit (ms) | own: predict {CANDIDATES} (ms) | own: held-out RMSE | friedrich: fit (ms) | friedrich: predict {CANDIDATES} (ms) | friedrich: held-out RMSE |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|");
    for n in [25, 50, 100, 200] {
        let (xs, ys) = sample(&mut sim, &mut rng, n);
        let (own_fit, own) = timed(|| {
            GaussianProcess::optimise(
                xs.clone(),
                &ys,
                &SAFE_BO_PRIORS,
                Hyperparameters::medians(&SAFE_BO_PRIORS, 3),
                // The tuner warm-starts and stops at 80; from cold, more.
                300,
            )
            .unwrap()
        });
        let (own_predict, _) = timed(|| own.predict_many(&candidates));
        let own_means: Vec<f64> = own.predict_many(&test_x).iter().map(|p| p.0).collect();
        let own_rmse = rmse(&own_means, &test_y);
        let (their_fit, theirs) = timed(|| {
            friedrich::gaussian_process::GaussianProcess::builder(xs.clone(), ys.clone())
                .set_kernel(friedrich::kernel::Matern2::default())
                .set_prior(friedrich::prior::ConstantPrior::new(0.0))
                .fit_kernel()
                .fit_prior()
                .train()
        });
        let (their_predict, _) = timed(|| theirs.predict_mean_variance(&candidates));
        let their_rmse = rmse(&theirs.predict(&test_x), &test_y);
        println!(
            "| {n} | {own_fit:.2} | {own_predict:.2} | {own_rmse:.3} | {their_fit:.2} | {their_predict:.2} | {their_rmse:.3} |"
        );
    }
}
