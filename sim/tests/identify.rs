//! Identification from step tests: parameters recovered from clean and from
//! noisy records, for each structure, fractional dead times included.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use sim::PlantModel;
use sim::identify::{Fit, Record, Structure, identify};

/// A unit step at sample 5.
fn step(samples: usize) -> Vec<f64> {
    (0..samples)
        .map(|n| if n >= 5 { 1.0 } else { 0.0 })
        .collect()
}

/// Steps between 0 and 1 held 5 to 20 s each (seeded): a multi-step test.
fn steps(samples: usize, dt: f64, seed: u64) -> Vec<f64> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let hold = rand_distr::Uniform::new(5.0 / dt, 20.0 / dt).unwrap();
    let mut u = Vec::with_capacity(samples);
    let mut level = 1.0;
    while u.len() < samples {
        let n = hold.sample(&mut rng) as usize;
        u.extend(std::iter::repeat_n(level, n));
        level = 1.0 - level;
    }
    u.truncate(samples);
    u
}

fn step_record(model: &PlantModel, dt: f64, samples: usize, noise: f64, seed: u64) -> Record {
    record(model, dt, step(samples), noise, seed)
}

/// The exact sampled response of `model` to `u`, with Gaussian noise of
/// `noise` × the output's largest change.
fn record(model: &PlantModel, dt: f64, u: Vec<f64>, noise: f64, seed: u64) -> Record {
    let y = sim::identify::response(model, dt, &u).unwrap();
    let change = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let normal = Normal::new(0.0, noise * change).unwrap();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let y = y.iter().map(|v| v + normal.sample(&mut rng)).collect();
    Record {
        sample_time: dt,
        u,
        y,
    }
}

fn of(fits: &[Fit], structure: Structure) -> &Fit {
    fits.iter().find(|f| f.structure == structure).unwrap()
}

fn within(fit: &Fit, gain: f64, taus: &[f64], dead_time: f64, tolerance: f64) {
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(fit.gain, gain) < tolerance, "K {} vs {gain}", fit.gain);
    for (a, b) in fit.time_constants.iter().zip(taus) {
        assert!(
            rel(*a, *b) < tolerance,
            "τ {:?} vs {taus:?}",
            fit.time_constants
        );
    }
    assert!(
        rel(fit.dead_time, dead_time) < tolerance,
        "θ {} vs {dead_time}",
        fit.dead_time
    );
}

/// The plants fitted: structure, model, and its gain, lags and dead time.
fn truths() -> [(Structure, PlantModel, f64, Vec<f64>, f64); 5] {
    [
        (
            Structure::Fopdt,
            PlantModel::fopdt(2.0, 10.0, 3.2).unwrap(),
            2.0,
            vec![10.0],
            3.2,
        ),
        (
            Structure::Sopdt,
            PlantModel::sopdt(1.5, 8.0, 3.0, 2.0).unwrap(),
            1.5,
            vec![8.0, 3.0],
            2.0,
        ),
        (
            Structure::Integrating,
            PlantModel::integrating(0.5, 2.0, 1.3).unwrap(),
            0.5,
            vec![2.0],
            1.3,
        ),
        // Shape parameters [1/ω, ζ]: ω = 0.5 rad/s, ζ = 0.25.
        (
            Structure::Oscillatory,
            PlantModel::oscillatory(1.2, 0.5, 0.25, 1.0).unwrap(),
            1.2,
            vec![2.0, 0.25],
            1.0,
        ),
        // An inverse response: 1.5 (1 − 3s) e^(−s)/((6s + 1)(2s + 1)).
        (
            Structure::SopdtZero,
            PlantModel::rational(&[-4.5, 1.5], &[12.0, 8.0, 1.0], 1.0).unwrap(),
            1.5,
            vec![6.0, 2.0, -3.0],
            1.0,
        ),
    ]
}

#[test]
fn clean_records_give_the_parameters_within_2_percent() {
    for (structure, model, gain, taus, theta) in truths() {
        let dt = if structure == Structure::Integrating {
            0.2
        } else {
            0.5
        };
        let fits = identify(&step_record(&model, dt, 300, 0.0, 1)).unwrap();
        assert_eq!(
            fits[0].structure, structure,
            "{structure:?} chosen as the best"
        );
        within(of(&fits, structure), gain, &taus, theta, 0.02);
        assert!(of(&fits, structure).nrmse < 1e-3);
    }
}

#[test]
fn noisy_records_give_the_parameters_within_10_percent() {
    // σ = 5 % of the output's change on every sample, logged at 0.1 s. A
    // single step leaves an SOPDT's second lag, and an integrating
    // process's lag, with standard errors of 15–20 % at this noise (the fit
    // reports them): their records are multi-step tests (±1 for the
    // integrator, so that its output stays bounded).
    let (dt, n) = (0.1, 1500);
    let cases = truths();
    for seed in 1..=3 {
        for (structure, model, gain, taus, theta) in &cases {
            let u = match structure {
                Structure::Fopdt | Structure::Oscillatory => step(n),
                Structure::Sopdt | Structure::SopdtZero => steps(n, dt, seed),
                Structure::Integrating => {
                    steps(n, dt, seed).iter().map(|v| 2.0 * v - 1.0).collect()
                }
            };
            let fits = identify(&record(model, dt, u, 0.05, seed)).unwrap();
            within(of(&fits, *structure), *gain, taus, *theta, 0.10);
            let errors = &of(&fits, *structure).relative_std_errors;
            assert!(
                errors.iter().all(|e| e.is_finite() && *e < 0.2),
                "{errors:?}"
            );
        }
    }
}

/// The reported standard errors against the spread of the fits over 24
/// noise seeds of one known plant: within a factor 1.5 for white noise,
/// and for correlated noise (AR(1), φ = 0.8, then quantised: what drift
/// and a coarse sensor leave), where the plain Gauss–Newton figure, which
/// takes every sample as independent, is `√((1 + φ)/(1 − φ)) = 3` times
/// too small.
#[test]
fn standard_errors_match_the_spread_over_noise_seeds() {
    let model = PlantModel::fopdt(2.0, 10.0, 3.0).unwrap();
    let (dt, n, seeds) = (0.5, 300, 24u64);
    let clean = sim::identify::response(&model, dt, &step(n)).unwrap();
    for (phi, quantum) in [(0.0, 0.0), (0.8, 0.02)] {
        let mut params: Vec<[f64; 3]> = Vec::new();
        let mut reported: Vec<[f64; 3]> = Vec::new();
        for seed in 0..seeds {
            let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(100 + seed);
            // σ = 2 % of the step's change for the noise as it stands.
            let innovation = 0.04 * (1.0f64 - phi * phi).sqrt();
            let normal = Normal::new(0.0, innovation).unwrap();
            let mut e = 0.0;
            let y = clean
                .iter()
                .map(|v| {
                    e = phi * e + normal.sample(&mut rng);
                    let noisy = v + e;
                    if quantum > 0.0 {
                        (noisy / quantum).round() * quantum
                    } else {
                        noisy
                    }
                })
                .collect();
            let record = Record {
                sample_time: dt,
                u: step(n),
                y,
            };
            let fits = identify(&record).unwrap();
            let f = of(&fits, Structure::Fopdt);
            params.push([f.gain, f.time_constants[0], f.dead_time]);
            let r = &f.relative_std_errors;
            reported.push([r[0], r[1], r[2]]);
        }
        for (k, name) in ["K", "τ", "θ"].iter().enumerate() {
            let values: Vec<f64> = params.iter().map(|p| p[k]).collect();
            let mean = values.iter().sum::<f64>() / seeds as f64;
            let spread = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>()
                / (seeds - 1) as f64)
                .sqrt()
                / mean;
            let said = reported.iter().map(|r| r[k]).sum::<f64>() / seeds as f64;
            let ratio = said / spread;
            assert!(
                (1.0 / 1.5..=1.5).contains(&ratio),
                "φ {phi}: {name}: reported {said:.4} against the spread {spread:.4} (ratio {ratio:.2})"
            );
        }
    }
}
