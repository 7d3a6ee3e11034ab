//! Property tests of the invariants of SEMANTICS §3 and §7.

use pid_core::{
    GainTable, Gains, OutputLimits, ParamRanges, Pid, PidConfig, PidLanes, SupervisorSettings,
    TableEntry,
};
use proptest::prelude::*;

/// Any f32, with the non-finite ones and the extremes over-represented.
fn any_sample() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -1e3f32..1e3,
        1 => any::<f32>(),
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(f32::MAX),
        1 => Just(-f32::MAX),
    ]
}

fn any_config() -> impl Strategy<Value = (PidConfig, Gains)> {
    (
        (0f32..20.0, 0f32..20.0, 0f32..20.0),
        (-100f32..100.0, 0.01f32..200.0),
        (0.01f32..2.0, 0f32..3.0, any::<bool>()),
    )
        .prop_map(|((kp, ti, td), (min, width), (dt, filter, bumpless))| {
            let config = PidConfig::new(OutputLimits::new(min, min + width).unwrap(), dt)
                .unwrap()
                .with_derivative_filter(filter)
                .unwrap()
                .with_bumpless_gain_change(bumpless);
            (config, Gains::new(kp, ti, td).unwrap())
        })
}

fn finite_trace(len: usize) -> impl Strategy<Value = Vec<(f32, f32)>> {
    proptest::collection::vec((-50f32..50.0, -50f32..50.0), 1..len)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn output_always_finite_and_within_limits(
        (config, gains) in any_config(),
        samples in proptest::collection::vec((any_sample(), any_sample()), 1..64),
    ) {
        let mut pid = Pid::new(&config, gains).unwrap();
        let limits = config.limits();
        for (setpoint, measurement) in samples {
            let u = pid.update(setpoint, measurement).unwrap_or_else(|f| f.output);
            prop_assert!(u.is_finite() && limits.contains(u), "u = {u}");
            prop_assert!(pid.integral().is_finite());
        }
    }

    /// At an upper saturation the integral never grows, at a lower one it
    /// never shrinks. The one exception is an unsaturated value landing
    /// exactly on the limit, recomputed here from P and D (no filter, so
    /// D = Kp·τD/Δt·(y_{n−1} − y_n)) in the law's own order of operations.
    #[test]
    fn integral_never_moves_further_into_saturation(
        (config, gains) in any_config(),
        samples in finite_trace(64),
    ) {
        let config = config.with_derivative_filter(0.0).unwrap().with_bumpless_gain_change(false);
        let mut pid = Pid::new(&config, gains).unwrap();
        let limits = config.limits();
        let kd = gains.kp() * gains.td() / config.sample_time();
        let mut previous = None;
        for (setpoint, measurement) in samples {
            let before = pid.integral();
            let u = pid.update(setpoint, measurement).unwrap();
            let after = pid.integral();
            let d = previous.map_or(0.0, |y_prev: f32| kd * (y_prev - measurement));
            let unsaturated = gains.kp() * (setpoint - measurement) + after + d;
            previous = Some(measurement);
            if u == limits.max() && after > before {
                prop_assert_eq!(unsaturated, limits.max());
            }
            if u == limits.min() && after < before {
                prop_assert_eq!(unsaturated, limits.min());
            }
        }
    }

    /// The controller against SEMANTICS §3 written out plainly (no filter, no
    /// rebase): the same values, sample after sample, saturated or not, so the
    /// common path and the general one implement the same law.
    #[test]
    fn matches_the_spec_law_bit_for_bit(
        (config, gains) in any_config(),
        samples in finite_trace(64),
    ) {
        let config = config.with_derivative_filter(0.0).unwrap().with_bumpless_gain_change(false);
        let mut pid = Pid::new(&config, gains).unwrap();
        let (limits, dt) = (config.limits(), config.sample_time());
        let kp = gains.kp();
        let ki = if gains.ti() == 0.0 { 0.0 } else { kp * dt / gains.ti() };
        let kd = kp * gains.td() / dt;
        let (mut integral, mut previous) = (0.0f32, None::<f32>);
        for (r, y) in samples {
            let e = r - y;
            let d = kd * previous.map_or(0.0, |p| p - y);
            let increment = ki * e;
            let v = kp * e + (integral + increment) + d;
            let winds_up = (v > limits.max() && increment > 0.0) || (v < limits.min() && increment < 0.0);
            if !winds_up {
                integral += increment;
            }
            let u = limits.clamp(kp * e + integral + d);
            previous = Some(y);
            // `==`, not bits: the controller adds `0·D_{n−1}` (the filter
            // pole), which can turn a −0 into +0 and nothing else.
            prop_assert_eq!(pid.update(r, y).unwrap(), u);
            prop_assert_eq!(pid.integral().to_bits(), integral.to_bits());
        }
    }

    /// `PidLanes` runs `Pid`'s law: one lane gives `Pid`'s bits, faults
    /// and safe outputs included.
    #[test]
    fn a_lane_is_a_pid(
        (config, gains) in any_config(),
        samples in proptest::collection::vec((any_sample(), any_sample()), 1..64),
        safe_output in any::<bool>(),
    ) {
        let config = if safe_output {
            config.with_fault_output(Some(config.limits().min())).unwrap()
        } else {
            config
        };
        let mut pid = Pid::new(&config, gains).unwrap();
        let mut lane = PidLanes::<f32>::new(&config, |_| gains).unwrap();
        for (setpoint, measurement) in samples {
            let expected = pid.update(setpoint, measurement);
            let got = lane.update(setpoint, measurement);
            prop_assert_eq!(got.faulted, expected.is_err());
            let u = expected.unwrap_or_else(|f| f.output);
            prop_assert_eq!(got.output.to_bits(), u.to_bits());
            prop_assert_eq!(lane.integral().to_bits(), pid.integral().to_bits());
        }
    }

    #[test]
    fn gain_change_keeps_integral_continuous(
        (config, gains) in any_config(),
        warmup in finite_trace(32),
        (kp, ti, td) in (0f32..20.0, 0f32..20.0, 0f32..20.0),
    ) {
        let config = config.with_bumpless_gain_change(false);
        let mut pid = Pid::new(&config, gains).unwrap();
        for (setpoint, measurement) in warmup {
            pid.update(setpoint, measurement).unwrap();
        }
        let before = pid.integral();
        pid.set_gains(Gains::new(kp, ti, td).unwrap()).unwrap();
        prop_assert_eq!(pid.integral(), before);
    }

    #[test]
    fn bumpless_gain_change_keeps_the_output(
        (config, gains) in any_config(),
        warmup in finite_trace(32),
        (kp, ti, td) in (0f32..20.0, 0f32..20.0, 0f32..20.0),
    ) {
        let config = config.with_bumpless_gain_change(true);
        let mut pid = Pid::new(&config, gains).unwrap();
        let mut last = (0.0, 0.0);
        for (setpoint, measurement) in warmup {
            pid.update(setpoint, measurement).unwrap();
            last = (setpoint, measurement);
        }
        let u = pid.output();
        pid.set_gains(Gains::new(kp, ti, td).unwrap()).unwrap();
        // Same setpoint and measurement: I = u − P − D, then u = P + I + D,
        // equal up to the rounding of that sum.
        let after = pid.update(last.0, last.1).unwrap();
        let scale = 1.0 + u.abs() + (kp * (last.0 - last.1)).abs();
        prop_assert!((after - u).abs() <= 1e-5 * scale, "u {} after {}", u, after);
    }
}

fn table_bytes() -> Vec<u8> {
    let g = |kp, ti, td| Gains::new(kp, ti, td).unwrap();
    let table = GainTable::<8>::new(
        1.0,
        OutputLimits::new(-20.0, 100.0).unwrap(),
        ParamRanges::PAPER,
        g(4.56, 8.85, 5.90),
        SupervisorSettings {
            benchmark_mse: 15.0,
            lambda: 1.0,
            episode_len: 200,
        },
        &[
            TableEntry {
                schedule: 0.3,
                gains: g(2.87, 12.92, 3.99),
            },
            TableEntry {
                schedule: 0.45,
                gains: g(2.1, 12.92, 3.99),
            },
            TableEntry {
                schedule: 0.6,
                gains: g(1.44, 12.92, 3.99),
            },
        ],
    )
    .unwrap();
    let mut bytes = vec![0; table.encoded_len()];
    table.encode(&mut bytes).unwrap();
    bytes
}

/// Every single-byte change anywhere (all 255 other values at every
/// offset: 31 620 tables) is refused. CRC-32 detects every burst of up to
/// 32 bits, so this holds by construction; the test proves the reader
/// checks it before trusting anything.
#[test]
fn every_flipped_byte_is_refused() {
    let bytes = table_bytes();
    let mut refused = 0;
    for at in 0..bytes.len() {
        for delta in 1..=255u8 {
            let mut mutated = bytes.clone();
            mutated[at] ^= delta;
            assert!(
                GainTable::<8>::decode(&mutated).is_err(),
                "byte {at} ^ {delta:#x} accepted"
            );
            refused += 1;
        }
    }
    assert_eq!(refused, bytes.len() * 255);
}

#[test]
fn every_truncation_is_refused() {
    let bytes = table_bytes();
    for len in 0..bytes.len() {
        assert!(
            GainTable::<8>::decode(&bytes[..len]).is_err(),
            "prefix of {len} accepted"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(10_000))]

    /// Several random changes at once, and random lengths: never accepted,
    /// never a panic.
    #[test]
    fn mutated_tables_are_refused(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), 1..=255u8), 1..8),
        cut in proptest::option::of(any::<prop::sample::Index>()),
        extra in proptest::collection::vec(any::<u8>(), 0..4),
    ) {
        let mut bytes = table_bytes();
        let original = bytes.clone();
        for (at, delta) in edits {
            let at = at.index(bytes.len());
            bytes[at] ^= delta;
        }
        if let Some(cut) = cut {
            bytes.truncate(cut.index(bytes.len()));
        }
        bytes.extend(extra);
        if bytes != original {
            prop_assert!(GainTable::<8>::decode(&bytes).is_err());
        }
    }

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let _ = GainTable::<8>::decode(&bytes);
    }
}
