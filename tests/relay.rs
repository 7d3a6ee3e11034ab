//! The relay experiment of `commission-core`, run on each process of the
//! benchmark suite that has a phase crossover, against the exact ultimate
//! point of its sampled loop (the gain margin of `Kp = 1` and its phase
//! crossover, from the exact frequency response — a path that shares no
//! code with the experiment).

use sim::Case;
use trainer::app::relay::{RelayOn, RelaySettings, exact_ultimate_point, relay};
use trainer::app::suite::batch;

/// `(name, Ku error %, Pu error %)` of every process with a phase
/// crossover, at noise `σ = fraction` of the oscillation's expected
/// amplitude `4d/(π Ku)`.
fn errors(fraction: f32, seed: u64) -> Vec<(&'static str, f64, f64)> {
    let mut out = Vec::new();
    for process in batch() {
        let definition = process.loop_file().resolve(Case::Two).unwrap();
        let Some(exact) = exact_ultimate_point(&definition).unwrap() else {
            continue;
        };
        let noise_free = RelaySettings {
            amplitude: None,
            noise_std: 0.0,
            seed,
            hysteresis: None,
            asymmetry: 0.0,
        };
        let amplitude = relay(&definition, &noise_free, &RelayOn::Model)
            .unwrap()
            .0
            .amplitude;
        let expected = 4.0 * f64::from(amplitude) / (std::f64::consts::PI * exact.ku);
        let settings = RelaySettings {
            noise_std: fraction * expected as f32,
            ..noise_free
        };
        let (report, _, _) = relay(&definition, &settings, &RelayOn::Model).unwrap();
        assert!(
            report.aborted.is_none(),
            "{}: {:?} after {} samples",
            process.name,
            report.aborted,
            report.samples
        );
        out.push((
            process.name,
            report.ku_error_pct.unwrap(),
            report.pu_error_pct.unwrap(),
        ));
    }
    out
}

#[test]
fn ku_and_pu_within_5_percent_noise_free() {
    let errors = errors(0.0, 1);
    eprintln!("{errors:#?}");
    assert!(errors.len() >= 8, "{errors:?}");
    for (name, ku, pu) in &errors {
        assert!(
            ku.abs() <= 5.0 && pu.abs() <= 5.0,
            "{name}: Ku {ku:+.2} %, Pu {pu:+.2} %"
        );
    }
}

#[test]
fn ku_and_pu_within_10_percent_at_2_percent_noise() {
    for seed in [1, 2, 3] {
        let errors = errors(0.02, seed);
        eprintln!("seed {seed}: {errors:#?}");
        for (name, ku, pu) in &errors {
            assert!(
                ku.abs() <= 10.0 && pu.abs() <= 10.0,
                "{name}, seed {seed}: Ku {ku:+.2} %, Pu {pu:+.2} %"
            );
        }
    }
}
