//! The device's relay and the host's reading of it on small plants: the
//! ultimate point, every way a run stops early, the bump, and outputs that
//! stay within the limits whatever the measurements.

use commission_core::{
    Abort, ExperimentError, Listened, MAX_BUDGET, MAX_TRIALS, Oscillation, PhaseLock, Progress,
    Relay, RelayConfig, RelayResult,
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

/// Runs `config` on `plant` from its state, measurements passed through
/// `corrupt(n, y)`, recording into `N` samples: how it ended, after how
/// many updates, and the record.
fn run<const N: usize>(
    config: &RelayConfig,
    plant: &mut Lag,
    mut corrupt: impl FnMut(u32, f32) -> f32,
) -> (Progress<u32>, u32, Vec<f32>, Vec<f32>) {
    let (mut y, mut u) = ([0.0; N], [0.0; N]);
    let mut relay = Relay::new(config, limits(), &mut y, &mut u).unwrap();
    for n in 0..=MAX_BUDGET {
        let sample = relay.update(corrupt(n, plant.y));
        assert!(limits().contains(sample.output), "{}", sample.output);
        match sample.progress {
            Progress::Running => plant.step(sample.output),
            done => {
                let held = relay.recorded();
                return (done, n + 1, y[..held].to_vec(), u[..held].to_vec());
            }
        }
    }
    panic!("the relay did not end");
}

/// The host's relay on a fresh `Lag::new(a, delay)` for each run, the
/// process's sign `sign`: listened to at rest, then runs of `samples`
/// recording their last `N`, locked by [`PhaseLock`].
fn lock<const N: usize>(
    a: f32,
    delay: usize,
    sign: f32,
    samples: u32,
) -> Result<RelayResult, Abort> {
    let listened = Listened::of(&[0.0; 32]).unwrap();
    let mut lock = PhaseLock::new(listened.centre, listened.hysteresis());
    loop {
        let mut config = RelayConfig::new(0.0, 0.5, samples)
            .around(listened.centre, listened.hysteresis())
            .with_lead(lock.lead())
            .recording_from(samples.saturating_sub(N as u32));
        if sign < 0.0 {
            config = config.reverse_acting();
        }
        let (progress, _, y, u) = run::<N>(&config, &mut Lag::new(a, delay), |_, y| sign * y);
        assert_eq!(progress, Progress::Done(y.len() as u32));
        let seen = Oscillation::measure(&y, &u, lock.lead(), sign < 0.0)?;
        if let Some(result) = lock.add(seen) {
            return Ok(result);
        }
    }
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
        let result = lock::<1024>(a, delay, 1.0, 2000).unwrap();
        let (ku, pu) = exact(f64::from(a), delay);
        let ku_error = f64::from(result.ultimate_gain) / ku - 1.0;
        let pu_error = f64::from(result.period_samples) / pu - 1.0;
        assert!(
            ku_error.abs() < 0.05 && pu_error.abs() < 0.05,
            "a = {a}, delay {delay}: Ku {} (exact {ku:.4}), Pu {} (exact {pu:.3}), {} runs",
            result.ultimate_gain,
            result.period_samples,
            result.trials
        );
        assert!(result.trials <= MAX_TRIALS);
        // A first-order lag turns as many samples after each switch as the
        // input takes to reach y: the line's delay + 1, whatever the lead.
        assert_eq!(
            result.dead_time_samples,
            (delay + 1) as f32,
            "a = {a}, delay {delay}"
        );
    }
}

#[test]
fn a_reverse_acting_process_gets_the_same_point() {
    // −G: the relay goes high when y is above the centre.
    let result = lock::<1024>(0.9, 3, -1.0, 2000).unwrap();
    let (ku, _) = exact(0.9, 3);
    assert!(
        (f64::from(result.ultimate_gain) / ku - 1.0).abs() < 0.05,
        "{result:?}"
    );
}

#[test]
fn every_abort_returns_the_output_to_rest_and_stays_there() {
    let config = RelayConfig::new(0.1, 0.5, 1000)
        .with_rest_output(-0.2)
        .with_safety_band(-0.6, 0.6);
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
        let mut relay = Relay::new(&config, limits(), &mut ys, &mut us).unwrap();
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
        // The samples before the abort are recorded, and no more.
        assert_eq!(relay.recorded(), 60, "{what}");
    }
}

#[test]
fn a_run_ends_at_its_budget_and_records_its_last_samples() {
    let config = RelayConfig::new(0.0, 0.5, 500).recording_from(500 - 64);
    let (progress, updates, y, u) = run::<64>(&config, &mut Lag::new(0.9, 3), |_, y| y);
    assert_eq!((progress, updates, y.len()), (Progress::Done(64), 501, 64));
    // The record is the run's last 64 samples: replayed here.
    let mut plant = Lag::new(0.9, 3);
    let (mut high, mut all) = (true, Vec::new());
    for _ in 0..500 {
        if plant.y > 0.0 {
            high = false;
        } else if plant.y < 0.0 {
            high = true;
        }
        let out = if high { 0.5 } else { -0.5 };
        all.push((plant.y, out));
        plant.step(out);
    }
    let tail: Vec<(f32, f32)> = y.iter().copied().zip(u.iter().copied()).collect();
    assert_eq!(tail, all[436..]);
}

#[test]
fn an_oscillation_that_never_settles_is_named() {
    // An oscillation that grows by a fifth every period (the measurement
    // scaled by 1.01 a sample): its peak-to-peak never agrees.
    let config = RelayConfig::new(0.0, 0.5, 500);
    let (progress, updates, y, u) = run::<1024>(&config, &mut Lag::new(0.9, 3), |n, y| {
        y * 1.01f32.powi(n as i32)
    });
    assert_eq!((progress, updates), (Progress::Done(500), 501));
    assert_eq!(
        Oscillation::measure(&y, &u, 0.0, false),
        Err(Abort::NotSettled)
    );
    // Nor does a record that never switches.
    assert_eq!(
        Oscillation::measure(&[0.0; 500], &[0.5; 500], 0.0, false),
        Err(Abort::NotSettled)
    );
}

#[test]
fn a_record_too_short_for_four_periods_is_named() {
    // Periods of ~40 samples; the record holds the last 64.
    let config = RelayConfig::new(0.0, 0.5, 2000).recording_from(2000 - 64);
    let (_, _, y, u) = run::<64>(&config, &mut Lag::new(0.95, 8), |_, y| y);
    assert_eq!(
        Oscillation::measure(&y, &u, 0.0, false),
        Err(Abort::RecordTooShort)
    );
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
    let ok = RelayConfig::new(0.0, 0.5, 100);
    assert_eq!(ok.check(l), Ok(()));
    let refused = [
        (
            RelayConfig::new(0.8, 0.5, 100),
            ExperimentError::OutsideLimits,
        ),
        (RelayConfig::new(0.0, -0.1, 100), ExperimentError::Amplitude),
        (
            RelayConfig::new(f32::NAN, 0.1, 100),
            ExperimentError::NonFinite,
        ),
        (ok.around(f32::INFINITY, 0.0), ExperimentError::NonFinite),
        (ok.around(0.0, -0.1), ExperimentError::Hysteresis),
        (ok.with_lead(2.5), ExperimentError::Lead),
        (ok.with_lead(f32::NAN), ExperimentError::NonFinite),
        (ok.with_safety_band(1.0, 1.0), ExperimentError::Band),
        (ok.with_safety_band(f32::NAN, 1.0), ExperimentError::Band),
        (RelayConfig::new(0.0, 0.5, 0), ExperimentError::Samples),
        // A run that would keep the device in the experiment for good.
        (
            RelayConfig::new(0.0, 0.5, MAX_BUDGET + 1),
            ExperimentError::Samples,
        ),
        (ok.recording_from(100), ExperimentError::Samples),
        (ok.with_rest_output(2.0), ExperimentError::OutsideLimits),
        (
            RelayConfig::bump(0.5, 0.6, 10),
            ExperimentError::OutsideLimits,
        ),
    ];
    for (config, why) in refused {
        assert_eq!(config.check(l), Err(why), "{config:?}");
        let (mut y, mut u) = ([0.0; 8], [0.0; 8]);
        assert_eq!(Relay::new(&config, l, &mut y, &mut u).err(), Some(why));
    }
    assert_eq!(RelayConfig::new(0.0, 0.5, MAX_BUDGET).check(l), Ok(()));
}

#[test]
fn a_bump_records_the_step_response_and_stops_at_the_band() {
    // Without a band: all 50 samples, then rest.
    let config = RelayConfig::bump(0.0, 0.5, 50);
    let (progress, updates, y, u) = run::<64>(&config, &mut Lag::new(0.9, 2), |_, y| y);
    assert_eq!((progress, updates), (Progress::Done(50), 51));
    assert!(u.iter().all(|&u| u == 0.5));
    assert_eq!(y.len(), 50);
    assert!(
        y.windows(2).all(|w| w[1] >= w[0]),
        "a monotone step response"
    );
    // With a band at 0.4 (80 % of the bump's final value): stopped there.
    let banded = config.with_safety_band(-0.1, 0.4);
    let (mut y, mut u) = ([0.0; 64], [0.0; 64]);
    let mut bump = Relay::new(&banded, limits(), &mut y, &mut u).unwrap();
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

#[test]
fn the_noise_band_is_the_records_mean_and_deviation() {
    let heard = Listened::of(&[1.0, 3.0, 1.0, 3.0]).unwrap();
    assert_eq!(heard.centre, 2.0);
    assert!((heard.spread - (4.0f32 / 3.0).sqrt()).abs() < 1e-6);
    assert_eq!(heard.hysteresis(), 3.0 * heard.spread);
    assert_eq!(Listened::of(&[]), None);
    assert_eq!(Listened::of(&[1.0, f32::NAN]), None);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn any_measurements_keep_the_output_within_the_limits_and_the_relay_ends(
        bias in -0.5f32..0.5,
        amplitude in 0.0f32..0.5,
        centre in -1.0f32..1.0,
        hysteresis in 0.0f32..0.2,
        lead in -2.0f32..2.0,
        measurements in prop::collection::vec(any::<f32>(), 1..64),
        repeat in 1usize..200,
    ) {
        let config = RelayConfig::new(bias, amplitude, 2000)
            .around(centre, hysteresis)
            .with_lead(lead)
            .recording_from(1000);
        let (mut ys, mut us) = ([0.0; 256], [0.0; 256]);
        let mut relay = Relay::new(&config, limits(), &mut ys, &mut us).unwrap();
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
        // The host's reading of any record ends too, and says why.
        let held = relay.recorded();
        let _ = Oscillation::measure(&ys[..held], &us[..held], lead, false);
    }
}
