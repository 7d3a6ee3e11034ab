//! The relay and bump experiments on small plants: their results, every
//! way they stop early, and outputs that stay within the limits whatever
//! the measurements.

use commission_core::{
    Abort, Bump, BumpConfig, ExperimentError, MAX_TRIALS, Progress, Relay, RelayConfig,
};
use pid_core::OutputLimits;
use proptest::prelude::*;

/// `y[n+1] = a y[n] + (1 − a) u[n − delay]`: a first-order lag of unit gain
/// with a dead time of `delay` samples.
struct Lag {
    a: f32,
    y: f32,
    line: Vec<f32>,
}

impl Lag {
    fn new(a: f32, delay: usize) -> Self {
        Self {
            a,
            y: 0.0,
            line: vec![0.0; delay + 1],
        }
    }

    fn step(&mut self, u: f32) {
        self.line.insert(0, u);
        let delayed = self.line.pop().unwrap();
        self.y = self.a * self.y + (1.0 - self.a) * delayed;
    }
}

fn limits() -> OutputLimits {
    OutputLimits::new(-1.0, 1.0).unwrap()
}

/// Runs `relay` on `plant`, measurements passed through `corrupt(n, y)`.
fn run_relay<const N: usize>(
    config: &RelayConfig,
    plant: &mut Lag,
    mut corrupt: impl FnMut(u32, f32) -> f32,
) -> (Progress<commission_core::RelayResult>, u32) {
    let (mut y, mut u) = ([0.0; N], [0.0; N]);
    let mut relay = Relay::new(config, &mut y, &mut u);
    for n in 0..100_000u32 {
        let sample = relay.update(corrupt(n, plant.y));
        assert!(limits().contains(sample.output), "{}", sample.output);
        match sample.progress {
            Progress::Running => plant.step(sample.output),
            done => return (done, n + 1),
        }
    }
    panic!("the relay did not end");
}

/// The exact ultimate point of the lag with delay under `u = −K y` (same
/// sample): the phase crossover of `(1−a) z^{−(d+2)} / (1 − a z^{−1})`
/// (the line holds `delay + 1` inputs, and `y` moves a sample after its
/// input).
fn exact(a: f64, delay: usize) -> (f64, f64) {
    let d = (delay + 2) as f64;
    let phase = |w: f64| {
        // arg of (1 − a e^{−jw})^{-1} e^{−j d w}
        -d * w - (a * w.sin()).atan2(1.0 - a * w.cos())
    };
    let (mut lo, mut hi) = (1e-6, std::f64::consts::PI);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if phase(mid) > -std::f64::consts::PI {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let w = 0.5 * (lo + hi);
    let magnitude = (1.0 - a) / ((1.0 - a * w.cos()).powi(2) + (a * w.sin()).powi(2)).sqrt();
    (1.0 / magnitude, std::f64::consts::TAU / w)
}

#[test]
fn a_settled_relay_gives_the_ultimate_point() {
    for (a, delay) in [(0.9, 3), (0.8, 1), (0.95, 8), (0.5, 5)] {
        let config = RelayConfig::new(limits(), 0.0, 0.5).unwrap();
        let (progress, _) = run_relay::<1024>(&config, &mut Lag::new(a, delay), |_, y| y);
        let Progress::Done(result) = progress else {
            panic!("a = {a}, delay {delay}: {progress:?}");
        };
        let (ku, pu) = exact(f64::from(a), delay);
        let ku_error = f64::from(result.ultimate_gain) / ku - 1.0;
        let pu_error = f64::from(result.period_samples) / pu - 1.0;
        assert!(
            ku_error.abs() < 0.05 && pu_error.abs() < 0.05,
            "a = {a}, delay {delay}: Ku {} (exact {ku:.4}), Pu {} (exact {pu:.3}), {} trials",
            result.ultimate_gain,
            result.period_samples,
            result.trials
        );
        assert!(result.trials <= MAX_TRIALS);
    }
}

#[test]
fn a_reverse_acting_process_gets_the_same_point() {
    // −G: the relay goes high when y is above the operating point.
    let config = RelayConfig::new(limits(), 0.0, 0.5)
        .unwrap()
        .reverse_acting();
    let mut plant = Lag::new(0.9, 3);
    let (mut ys, mut us) = ([0.0; 1024], [0.0; 1024]);
    let mut relay = Relay::new(&config, &mut ys, &mut us);
    let result = loop {
        let sample = relay.update(-plant.y);
        match sample.progress {
            Progress::Running => plant.step(sample.output),
            Progress::Done(r) => break r,
            Progress::Aborted(why) => panic!("{why:?}"),
        }
    };
    let (ku, _) = exact(0.9, 3);
    assert!(
        (f64::from(result.ultimate_gain) / ku - 1.0).abs() < 0.05,
        "{result:?}"
    );
}

#[test]
fn every_abort_returns_the_output_to_rest_and_stays_there() {
    let config = RelayConfig::new(limits(), 0.1, 0.5)
        .unwrap()
        .with_rest_output(-0.2)
        .unwrap()
        .with_safety_band(-0.6, 0.6)
        .unwrap();
    type Corrupt = Box<dyn FnMut(u32, f32) -> f32>;
    let cases: [(&str, Abort, Corrupt); 3] = [
        (
            "NaN",
            Abort::NonFinite,
            Box::new(|n, y| if n == 60 { f32::NAN } else { y }),
        ),
        (
            "∞",
            Abort::NonFinite,
            Box::new(|n, y| if n == 60 { f32::INFINITY } else { y }),
        ),
        (
            "a spike",
            Abort::OutOfBand,
            Box::new(|n, y| if n == 60 { 0.8 } else { y }),
        ),
    ];
    for (what, expected, corrupt) in cases {
        let (mut ys, mut us) = ([0.0; 1024], [0.0; 1024]);
        let mut relay = Relay::new(&config, &mut ys, &mut us);
        let mut plant = Lag::new(0.9, 3);
        let mut corrupt = corrupt;
        let mut stopped = None;
        for n in 0..200 {
            let sample = relay.update(corrupt(n, plant.y));
            if let Some(why) = stopped {
                assert_eq!(sample.output, -0.2, "{what}");
                assert_eq!(sample.progress, Progress::Aborted(why), "{what}");
            } else if let Progress::Aborted(why) = sample.progress {
                assert_eq!((why, n), (expected, 60), "{what}");
                assert_eq!(sample.output, -0.2, "{what}");
                stopped = Some(why);
            }
            plant.step(sample.output);
        }
        assert!(stopped.is_some(), "{what}");
    }
}

#[test]
fn an_oscillation_that_never_settles_stops_at_the_budget() {
    // A measurement that jumps about without a rhythm.
    let config = RelayConfig::new(limits(), 0.0, 0.5)
        .unwrap()
        .with_budget(500)
        .unwrap();
    let mut state = 12345u32;
    let (progress, samples) = run_relay::<1024>(&config, &mut Lag::new(0.9, 3), |_, _| {
        state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
        (state >> 16) as f32 / 32768.0 - 1.0
    });
    assert_eq!(progress, Progress::Aborted(Abort::NotSettled));
    assert_eq!(samples, 501);
}

#[test]
fn a_record_too_short_for_two_periods_is_named() {
    // Periods of ~40 samples; the record holds 32.
    let config = RelayConfig::new(limits(), 0.0, 0.5).unwrap();
    let (progress, _) = run_relay::<32>(&config, &mut Lag::new(0.95, 8), |_, y| y);
    assert_eq!(progress, Progress::Aborted(Abort::RecordTooShort));
}

#[test]
fn every_abort_is_read_back_from_its_code() {
    for abort in [
        Abort::NonFinite,
        Abort::OutOfBand,
        Abort::NotSettled,
        Abort::RecordTooShort,
    ] {
        assert_eq!(Abort::from_code(abort.code()), Some(abort));
    }
    assert_eq!(Abort::from_code(0), None);
    assert_eq!(Abort::from_code(5), None);
}

#[test]
fn configurations_that_cannot_run_are_refused() {
    let l = limits();
    assert_eq!(
        RelayConfig::new(l, 0.8, 0.5).err(),
        Some(ExperimentError::OutsideLimits)
    );
    assert_eq!(
        RelayConfig::new(l, 0.0, 0.0).err(),
        Some(ExperimentError::Amplitude)
    );
    assert_eq!(
        RelayConfig::new(l, f32::NAN, 0.1).err(),
        Some(ExperimentError::NonFinite)
    );
    let ok = RelayConfig::new(l, 0.0, 0.5).unwrap();
    assert_eq!(
        ok.with_hysteresis(-0.1).err(),
        Some(ExperimentError::Hysteresis)
    );
    assert_eq!(
        ok.with_safety_band(1.0, 1.0).err(),
        Some(ExperimentError::Band)
    );
    assert_eq!(
        ok.with_safety_band(f32::NAN, 1.0).err(),
        Some(ExperimentError::Band)
    );
    assert_eq!(ok.with_budget(3).err(), Some(ExperimentError::Samples));
    // A budget that would keep the device in the experiment for good.
    assert_eq!(
        ok.with_budget(commission_core::MAX_BUDGET + 1).err(),
        Some(ExperimentError::Samples)
    );
    assert!(ok.with_budget(commission_core::MAX_BUDGET).is_ok());
    assert_eq!(
        ok.with_rest_output(2.0).err(),
        Some(ExperimentError::OutsideLimits)
    );
    assert_eq!(
        BumpConfig::new(l, 0.5, 0.6, 10).err(),
        Some(ExperimentError::OutsideLimits)
    );
    assert_eq!(
        BumpConfig::new(l, 0.0, 0.0, 10).err(),
        Some(ExperimentError::Amplitude)
    );
    assert_eq!(
        BumpConfig::new(l, 0.0, 0.5, 0).err(),
        Some(ExperimentError::Samples)
    );
    let bump = BumpConfig::new(l, 0.0, 0.5, 100).unwrap();
    let (mut y, mut u) = ([0.0; 64], [0.0; 64]);
    assert_eq!(
        Bump::new(&bump, &mut y, &mut u).err(),
        Some(ExperimentError::Samples)
    );
}

#[test]
fn a_bump_records_the_step_response_and_stops_at_the_band() {
    // Without a band: all 50 samples, then rest.
    let config = BumpConfig::new(limits(), 0.0, 0.5, 50).unwrap();
    let (mut y, mut u) = ([0.0; 64], [0.0; 64]);
    let mut bump = Bump::new(&config, &mut y, &mut u).unwrap();
    let mut plant = Lag::new(0.9, 2);
    let mut done_at = None;
    for n in 1..=60u32 {
        let sample = bump.update(plant.y);
        match sample.progress {
            Progress::Running => assert_eq!(sample.output, 0.5),
            Progress::Done(k) => {
                assert_eq!(sample.output, 0.0);
                done_at.get_or_insert((n, k));
            }
            Progress::Aborted(why) => panic!("{why:?}"),
        }
        plant.step(sample.output);
    }
    assert_eq!(done_at, Some((50, 50)));
    let ys: Vec<f32> = bump.record().iter().map(|(y, _)| y).collect();
    assert_eq!(ys.len(), 50);
    assert!(
        ys.windows(2).all(|w| w[1] >= w[0]),
        "a monotone step response"
    );
    // With a band at 0.4 (80 % of the bump's final value): stopped there.
    let banded = config.with_safety_band(-0.1, 0.4).unwrap();
    let (mut y, mut u) = ([0.0; 64], [0.0; 64]);
    let mut bump = Bump::new(&banded, &mut y, &mut u).unwrap();
    let mut plant = Lag::new(0.9, 2);
    let stopped = (1..=60u32).find_map(|n| {
        let sample = bump.update(plant.y);
        plant.step(sample.output);
        match sample.progress {
            Progress::Aborted(why) => Some((n, why, sample.output)),
            _ => None,
        }
    });
    let (n, why, output) = stopped.unwrap();
    assert_eq!((why, output), (Abort::OutOfBand, 0.0));
    // 0.5 (1 − 0.9^k) > 0.4 from k = 16, after the 2-sample delay.
    assert!((17..=20).contains(&n), "{n}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn any_measurements_keep_the_output_within_the_limits_and_the_relay_ends(
        bias in -0.5f32..0.5,
        amplitude in 0.01f32..0.5,
        measurements in prop::collection::vec(any::<f32>(), 1..64),
        repeat in 1usize..200,
    ) {
        let config = RelayConfig::new(limits(), bias, amplitude)
            .unwrap()
            .with_budget(2000)
            .unwrap();
        let (mut ys, mut us) = ([0.0; 256], [0.0; 256]);
        let mut relay = Relay::new(&config, &mut ys, &mut us);
        let mut ended = false;
        for (n, &y) in measurements.iter().cycle().take(measurements.len() * repeat + 2001).enumerate() {
            let sample = relay.update(y);
            prop_assert!(limits().contains(sample.output) && sample.output.is_finite());
            if sample.progress != Progress::Running {
                ended = true;
                prop_assert_eq!(sample.output, bias);
                prop_assert!(n <= 2000);
                break;
            }
        }
        prop_assert!(ended, "the relay ran past its budget");
    }

    #[test]
    fn any_measurements_keep_the_bump_within_the_limits(
        measurements in prop::collection::vec(any::<f32>(), 1..100),
    ) {
        let config = BumpConfig::new(limits(), -0.5, 1.2, 80).unwrap();
        let (mut ys, mut us) = ([0.0; 80], [0.0; 80]);
        let mut bump = Bump::new(&config, &mut ys, &mut us).unwrap();
        for &y in &measurements {
            let sample = bump.update(y);
            prop_assert!(limits().contains(sample.output));
        }
    }
}
