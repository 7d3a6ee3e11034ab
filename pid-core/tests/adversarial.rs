//! The core's edge cases found by adversarial testing (the hardening
//! issue), kept as tests: faults that stuck, scalar and lane laws that
//! disagreed at the edge of the f32 domain.

mod common;

use common::SplitMix;
use pid_core::{Gains, OutputLimits, Pid, PidConfig, PidLanes};

#[test]
fn a_fault_does_not_stick() {
    // Finite samples that left the controller faulting on every later
    // ordinary sample until `reset()`: the law faulted on `I + D + u`
    // overflowing, and a fault keeps the state, so the same sum came back.
    let config = PidConfig::new(OutputLimits::new(-20.0, 100.0).unwrap(), 1.0)
        .unwrap()
        .with_derivative_filter(5.0)
        .unwrap();
    let mut pid = Pid::new(&config, Gains::new(1.0, 8.85, 5.9).unwrap()).unwrap();
    for (r, y) in [(f32::MAX, f32::MAX), (f32::MAX, f32::MAX), (-1e38, 1e38)] {
        assert!(pid.update(r, y).is_ok());
    }
    for _ in 0..10 {
        let u = pid.update(7.5, 1.0).unwrap();
        assert!((-20.0..=100.0).contains(&u));
    }
    // A real fault (NaN) is one sample's, and the next finite one runs.
    assert!(pid.update(7.5, f32::NAN).is_err());
    assert!(pid.update(7.5, 1.0).is_ok());
}

#[test]
fn a_huge_gain_saturates_instead_of_faulting() {
    // Kp = 1e38 passes `Gains::new`; `Kp·e` overflows to ∞, which is an
    // output beyond the limits, not a fault.
    let config = PidConfig::new(OutputLimits::new(0.0, 100.0).unwrap(), 1.0).unwrap();
    let mut pid = Pid::new(&config, Gains::new(1e38, 0.0, 0.0).unwrap()).unwrap();
    assert_eq!(pid.update(7.5, 0.0), Ok(100.0));
    assert_eq!(pid.update(7.5, 10.0), Ok(0.0));
}

#[test]
fn scalar_and_lanes_agree_with_limits_at_f32_max() {
    let config = PidConfig::new(OutputLimits::new(-f32::MAX, f32::MAX).unwrap(), 1.0).unwrap();
    let gains = Gains::new(1.0, 1.0, 0.0).unwrap();
    let mut pid = Pid::new(&config, gains).unwrap();
    let mut lanes = PidLanes::<f32>::new(&config, |_| gains).unwrap();
    for _ in 0..3 {
        let scalar = pid.update(1e38, 0.0);
        let lane = lanes.update(1e38, 0.0);
        assert_eq!(lane.faulted, scalar.is_err());
        assert_eq!(
            lane.output.to_bits(),
            scalar.unwrap_or_else(|f| f.output).to_bits()
        );
    }
}

/// A configuration and gains from random bit patterns: every finite value
/// `PidConfig`, `OutputLimits` and `Gains` accept, extremes included.
fn random_controller(rng: &mut SplitMix) -> Option<(PidConfig, Gains)> {
    let (a, b) = (rng.finite(), rng.finite());
    let limits = OutputLimits::new(a.min(b), a.max(b)).ok()?;
    let config = PidConfig::new(limits, rng.gain())
        .ok()?
        .with_derivative_filter(if rng.next() & 1 == 0 { 0.0 } else { rng.gain() })
        .ok()?
        .with_bumpless_gain_change(rng.next() & 1 == 0)
        .with_fault_output(if rng.next() & 1 == 0 {
            None
        } else {
            Some(limits.min())
        })
        .ok()?;
    let gains = Gains::new(rng.gain(), rng.gain(), rng.gain()).ok()?;
    // Gains whose discrete coefficients overflow are refused by both.
    Pid::new(&config, gains).ok()?;
    Some((config, gains))
}

/// The goal: scalar and lane law bit-identical over 10⁷ samples of
/// arbitrary bit patterns (NaN, ±∞, subnormals, ±f32::MAX), on random
/// configurations, output and fault flag and integral.
#[test]
fn scalar_and_lane_laws_agree_on_ten_million_arbitrary_samples() {
    let mut rng = SplitMix(15);
    let mut samples = 0u32;
    while samples < 10_000_000 {
        let Some((config, gains)) = random_controller(&mut rng) else {
            continue;
        };
        let mut pid = Pid::new(&config, gains).unwrap();
        let mut lanes = PidLanes::<f32>::new(&config, |_| gains).unwrap();
        for _ in 0..1000 {
            // Ordinary values a third of the time, so that the state grows
            // from finite samples too.
            let mut sample = || {
                if rng.next().is_multiple_of(3) {
                    rng.unit() * 200.0 - 100.0
                } else {
                    rng.bits()
                }
            };
            let (r, y) = (sample(), sample());
            let scalar = pid.update(r, y);
            let lane = lanes.update(r, y);
            let u = scalar.unwrap_or_else(|f| f.output);
            assert_eq!(
                (
                    lane.faulted,
                    lane.output.to_bits(),
                    lanes.integral().to_bits()
                ),
                (scalar.is_err(), u.to_bits(), pid.integral().to_bits()),
                "{config:?} {gains:?} at ({r}, {y})"
            );
            assert!(u.is_finite() && config.limits().min() <= u && u <= config.limits().max());
            samples += 1;
        }
    }
}
