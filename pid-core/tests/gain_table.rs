//! Gain-table layout, checks and interpolation through the public API.

mod common;

use pid_core::{
    CONTROLLER_BLOCK_LEN, ConfigError, ControllerSettings, FORMAT_VERSION, GainTable,
    GainTableView, Gains, OutputLimits, ParamRanges, RULE_BLOCK_LEN, RuleKind, RuleSettings,
    SupervisorSettings, TableEntry, TableError, encoded_len,
};

const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

fn gains(kp: f32, ti: f32, td: f32) -> Gains {
    Gains::new(kp, ti, td).unwrap()
}

fn table() -> GainTable<4> {
    GainTable::new(
        1.0,
        OutputLimits::new(-20.0, 100.0).unwrap(),
        ParamRanges::PAPER,
        gains(4.56, 8.85, 5.90),
        SupervisorSettings {
            benchmark_mse: 15.0,
            lambda: 1.0,
            episode_len: 200,
        },
        &[
            TableEntry {
                schedule: 0.3,
                gains: gains(2.87, 12.92, 3.99),
            },
            TableEntry {
                schedule: 0.6,
                gains: gains(1.44, 12.92, 3.99),
            },
        ],
    )
    .unwrap()
}

fn bytes() -> Vec<u8> {
    let t = table();
    let mut buffer = vec![0; t.encoded_len()];
    assert_eq!(t.encode(&mut buffer), Ok(buffer.len()));
    buffer
}

/// Rewrites the CRC so that a deliberate change reaches the value checks.
fn reseal(bytes: &mut [u8]) {
    let body = bytes.len() - 4;
    let crc = CRC.checksum(&bytes[..body]);
    bytes[body..].copy_from_slice(&crc.to_le_bytes());
}

fn put_f32(bytes: &mut [u8], at: usize, value: f32) {
    bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
    reseal(bytes);
}

#[test]
fn layout_matches_the_documented_offsets() {
    let b = bytes();
    assert_eq!(b.len(), encoded_len(2).unwrap());
    assert_eq!(b.len(), 72 + 2 * 16 + 4);
    assert_eq!(&b[0..4], b"PIDG");
    // The paper's rule: version 1, readable by version-1 readers.
    assert_eq!(u16::from_le_bytes([b[4], b[5]]), 1);
    assert_eq!(u16::from_le_bytes([b[6], b[7]]), 2);
    assert_eq!(u32::from_le_bytes(b[8..12].try_into().unwrap()), 108);
    let f = |at: usize| f32::from_le_bytes(b[at..at + 4].try_into().unwrap());
    assert_eq!(f(12), 1.0);
    assert_eq!((f(16), f(20)), (-20.0, 100.0));
    assert_eq!(
        [f(24), f(28), f(32), f(36), f(40), f(44)],
        [0.0, 10.0, 0.0, 15.0, 0.0, 10.0]
    );
    assert_eq!([f(48), f(52), f(56)], [4.56, 8.85, 5.90]);
    assert_eq!((f(60), f(64)), (15.0, 1.0));
    assert_eq!(u32::from_le_bytes(b[68..72].try_into().unwrap()), 200);
    assert_eq!([f(72), f(76), f(80), f(84)], [0.3, 2.87, 12.92, 3.99]);
    assert_eq!([f(88), f(92), f(96), f(100)], [0.6, 1.44, 12.92, 3.99]);
    assert_eq!(
        u32::from_le_bytes(b[104..108].try_into().unwrap()),
        CRC.checksum(&b[..104])
    );
}

#[test]
fn round_trip() {
    assert_eq!(GainTable::<4>::decode(&bytes()), Ok(table()));
    assert_eq!(
        GainTable::<2>::decode(&bytes()).unwrap().entries(),
        table().entries()
    );
}

#[test]
fn header_errors() {
    let mut b = bytes();
    b[0] = b'X';
    assert_eq!(GainTable::<4>::decode(&b), Err(TableError::BadMagic));

    let mut b = bytes();
    b[4] = 4;
    assert_eq!(
        GainTable::<4>::decode(&b),
        Err(TableError::UnsupportedVersion(4))
    );

    let mut b = bytes();
    b[6] = 0;
    assert_eq!(GainTable::<4>::decode(&b), Err(TableError::NoEntries));

    assert_eq!(
        GainTable::<1>::decode(&bytes()),
        Err(TableError::TooManyEntries {
            count: 2,
            capacity: 1
        })
    );

    let b = bytes();
    assert_eq!(
        GainTable::<4>::decode(&b[..b.len() - 1]),
        Err(TableError::LengthMismatch {
            expected: 108,
            actual: 107
        })
    );
    let mut padded = bytes();
    padded.push(0);
    assert!(matches!(
        GainTable::<4>::decode(&padded),
        Err(TableError::LengthMismatch { .. })
    ));

    let mut b = bytes();
    b[80] ^= 1;
    assert!(matches!(
        GainTable::<4>::decode(&b),
        Err(TableError::ChecksumMismatch { .. })
    ));
}

#[test]
fn value_errors_behind_a_valid_checksum() {
    let cases: [(usize, f32, TableError); 8] = [
        (
            12,
            0.0,
            TableError::InvalidParameter(ConfigError::ZeroSampleTime),
        ),
        (16, f32::NAN, TableError::NonFinite { offset: 16 }),
        (
            20,
            -30.0,
            TableError::InvalidParameter(ConfigError::EmptyOutputRange),
        ),
        (28, -1.0, TableError::EmptyRange),
        (48, 11.0, TableError::OutOfRange(None)),
        (64, 0.5, TableError::InvalidSupervisor),
        (92, 10.5, TableError::OutOfRange(Some(1))),
        (88, 0.3, TableError::UnsortedSchedule(1)),
    ];
    for (at, value, expected) in cases {
        let mut b = bytes();
        put_f32(&mut b, at, value);
        assert_eq!(
            GainTable::<4>::decode(&b),
            Err(expected),
            "offset {at} = {value}"
        );
    }
    for at in [16, 24, 48, 60, 76, 88] {
        let mut b = bytes();
        put_f32(&mut b, at, f32::INFINITY);
        assert_eq!(
            GainTable::<4>::decode(&b),
            Err(TableError::NonFinite { offset: at })
        );
    }
}

#[test]
fn interpolation_between_entries_further_apart_than_f32_max() {
    let t = GainTable::<2>::new(
        1.0,
        OutputLimits::new(0.0, 100.0).unwrap(),
        ParamRanges::PAPER,
        gains(2.87, 12.92, 3.99),
        SupervisorSettings {
            benchmark_mse: 15.0,
            lambda: 1.0,
            episode_len: 200,
        },
        &[
            TableEntry {
                schedule: -3e38,
                gains: gains(0.0, 10.0, 0.0),
            },
            TableEntry {
                schedule: 3e38,
                gains: gains(6.0, 10.0, 0.0),
            },
        ],
    )
    .unwrap();
    let mid = t.gains_at(0.0).unwrap();
    assert_eq!((mid.kp(), mid.ti(), mid.td()), (3.0, 10.0, 0.0));
}

#[test]
fn interpolation_is_linear_and_clamped() {
    let t = table();
    assert_eq!(t.gains_at(0.0), Ok(gains(2.87, 12.92, 3.99)));
    assert_eq!(t.gains_at(0.3), Ok(gains(2.87, 12.92, 3.99)));
    assert_eq!(t.gains_at(0.6), Ok(gains(1.44, 12.92, 3.99)));
    assert_eq!(t.gains_at(5.0), Ok(gains(1.44, 12.92, 3.99)));
    let mid = t.gains_at(0.4).unwrap();
    assert!((mid.kp() - (2.87 - (2.87 - 1.44) / 3.0)).abs() < 1e-6);
    assert_eq!(mid.ti(), 12.92);
    assert_eq!(t.gains_at(f32::NAN), Err(TableError::NonFiniteSchedule));
}

#[test]
fn encoder_refuses_a_short_buffer() {
    let mut small = [0u8; 50];
    assert_eq!(
        table().encode(&mut small),
        Err(TableError::BufferTooSmall { needed: 108 })
    );
}

fn two_entry_table(ranges: ParamRanges, first: TableEntry, last: TableEntry) -> GainTable<2> {
    GainTable::new(
        1.0,
        OutputLimits::new(0.0, 100.0).unwrap(),
        ranges,
        first.gains,
        SupervisorSettings {
            benchmark_mse: 15.0,
            lambda: 1.0,
            episode_len: 200,
        },
        &[first, last],
    )
    .unwrap()
}

#[test]
fn interpolation_is_exact_at_the_entries_and_stays_within_them() {
    use pid_core::ParamRange;
    let wide = ParamRange {
        min: 0.0,
        max: f32::MAX,
    };
    let ranges = ParamRanges {
        kp: ParamRange {
            min: 0.7,
            max: 10.0,
        },
        ti: wide,
        td: wide,
    };
    // The adversarial cases of the hardening issue: 10 → 0.7 ended at
    // 0.6999998 (outside the Kp range), τI 1.4171574e38 → f32::MAX at ∞.
    let first = TableEntry {
        schedule: 0.1,
        gains: gains(10.0, 1.417_157_4e38, 0.0),
    };
    let last = TableEntry {
        schedule: 0.7,
        gains: gains(0.7, f32::MAX, 3.0),
    };
    let t = two_entry_table(ranges, first, last);
    assert_eq!(t.gains_at(0.7), Ok(last.gains));
    assert_eq!(t.gains_at(0.1), Ok(first.gains));
    for k in 0..=1000u16 {
        let g = t.gains_at(0.1 + 0.6 * f32::from(k) / 1000.0).unwrap();
        assert!((0.7..=10.0).contains(&g.kp()), "{g:?}");
        assert!(g.ti().is_finite() && g.ti() >= 1.417_157_4e38, "{g:?}");
        assert!((0.0..=3.0).contains(&g.td()), "{g:?}");
    }
}

/// The goal: 10⁶ random interpolations over random valid tables,
/// none outside the entries' hull (so none outside the ranges, which hold
/// the entries), each exact at the entries and monotone between them.
#[test]
fn a_million_random_interpolations_stay_within_the_entries() {
    let mut rng = common::SplitMix(2026);
    let hull = |a: f32, b: f32, v: f32| v.is_finite() && a.min(b) <= v && v <= a.max(b);
    for _ in 0..10_000 {
        let (s0, s1) = (rng.finite(), rng.finite());
        if s0 == s1 {
            continue;
        }
        let entry = |schedule, rng: &mut common::SplitMix| TableEntry {
            schedule,
            gains: gains(rng.gain(), rng.gain(), rng.gain()),
        };
        let (first, last) = (entry(s0.min(s1), &mut rng), entry(s0.max(s1), &mut rng));
        let hull_ranges = {
            let range = |f: fn(&Gains) -> f32| pid_core::ParamRange {
                min: f(&first.gains).min(f(&last.gains)),
                max: f(&first.gains).max(f(&last.gains)),
            };
            ParamRanges {
                kp: range(Gains::kp),
                ti: range(Gains::ti),
                td: range(Gains::td),
            }
        };
        let t = two_entry_table(hull_ranges, first, last);
        assert_eq!(t.gains_at(first.schedule), Ok(first.gains));
        assert_eq!(t.gains_at(last.schedule), Ok(last.gains));
        let mut previous = first.gains;
        let mut schedules: Vec<f32> = (0..98)
            .map(|_| {
                let u = (rng.next() >> 40) as f32 / (1u64 << 24) as f32;
                first.schedule + u * (last.schedule - first.schedule)
            })
            .filter(|s| s.is_finite())
            .collect();
        schedules.sort_by(f32::total_cmp);
        for s in schedules {
            let g = t.gains_at(s).unwrap();
            let (a, b) = (first.gains, last.gains);
            assert!(
                hull(a.kp(), b.kp(), g.kp()),
                "{first:?} {last:?} at {s}: {g:?}"
            );
            assert!(
                hull(a.ti(), b.ti(), g.ti()),
                "{first:?} {last:?} at {s}: {g:?}"
            );
            assert!(
                hull(a.td(), b.td(), g.td()),
                "{first:?} {last:?} at {s}: {g:?}"
            );
            assert!(hull_ranges.contains(&g));
            // Monotone: never back towards the first entry.
            let towards = |p: f32, v: f32, a: f32, b: f32| (v - p) * (b - a) >= 0.0 || v == p;
            assert!(
                towards(previous.kp(), g.kp(), a.kp(), b.kp()),
                "{first:?} {last:?} at {s}"
            );
            assert!(
                towards(previous.ti(), g.ti(), a.ti(), b.ti()),
                "{first:?} {last:?} at {s}"
            );
            assert!(
                towards(previous.td(), g.td(), a.td(), b.td()),
                "{first:?} {last:?} at {s}"
            );
            previous = g;
        }
    }
}

#[test]
fn a_switching_level_that_overflows_is_refused() {
    // λ·R_bmk = 6e38 is ∞ in f32: the supervisor could not be built from
    // the table, so the table is refused, written or read.
    let settings = SupervisorSettings {
        benchmark_mse: 3e38,
        lambda: 2.0,
        episode_len: 200,
    };
    let make = |supervisor| {
        GainTable::<1>::new(
            1.0,
            OutputLimits::new(0.0, 100.0).unwrap(),
            ParamRanges::PAPER,
            gains(4.56, 8.85, 5.9),
            supervisor,
            &[TableEntry {
                schedule: 0.0,
                gains: gains(4.56, 8.85, 5.9),
            }],
        )
    };
    assert_eq!(make(settings).err(), Some(TableError::InvalidSupervisor));
    let fine = make(SupervisorSettings {
        lambda: 1.0,
        ..settings
    })
    .unwrap();
    let mut bytes = vec![0; fine.encoded_len()];
    fine.encode(&mut bytes).unwrap();
    let lambda_at = 64;
    assert_eq!(
        f32::from_le_bytes(bytes[lambda_at..lambda_at + 4].try_into().unwrap()),
        1.0
    );
    put_f32(&mut bytes, lambda_at, 2.0);
    assert_eq!(
        GainTable::<1>::decode(&bytes).err(),
        Some(TableError::InvalidSupervisor)
    );
}

fn combined_rule() -> RuleSettings {
    RuleSettings {
        kind: RuleKind::Combined,
        trajectory: core::array::from_fn(|k| (k as f32 + 1.0) / 16.0),
        ..RuleSettings::PAPER
    }
}

fn v2_bytes() -> Vec<u8> {
    let t = table().with_rule(combined_rule()).unwrap();
    let mut buffer = vec![0; t.encoded_len()];
    assert_eq!(t.encode(&mut buffer), Ok(buffer.len()));
    buffer
}

#[test]
fn a_table_of_another_rule_is_version_2_with_its_rule_block() {
    let b = v2_bytes();
    assert_eq!(u16::from_le_bytes([b[4], b[5]]), 2);
    assert_eq!(b.len(), 72 + RULE_BLOCK_LEN + 2 * 16 + 4);
    assert_eq!(RULE_BLOCK_LEN, 76);
    let f = |at: usize| f32::from_le_bytes(b[at..at + 4].try_into().unwrap());
    assert_eq!((b[72], b[73], b[74], b[75]), (3, 4, 0, 0)); // combined, 4 rises
    assert_eq!((f(76), f(80)), (0.9, 0.1));
    assert_eq!((f(84), f(144)), (1.0 / 16.0, 1.0));
    assert_eq!([f(148), f(152)], [0.3, 2.87]); // the first entry
    let decoded = GainTable::<4>::decode(&b).unwrap();
    assert_eq!(decoded.rule(), combined_rule());
    assert_eq!(decoded, table().with_rule(combined_rule()).unwrap());
    let view = GainTableView::new(&b).unwrap();
    assert_eq!((view.version(), view.rule()), (2, combined_rule()));
    assert_eq!(view.gains_at(0.3), Ok(gains(2.87, 12.92, 3.99)));
    // A version-1 table reads as the paper's rule.
    assert_eq!(
        GainTableView::new(&bytes()).unwrap().rule(),
        RuleSettings::PAPER
    );
}

#[test]
fn a_rule_block_out_of_range_is_refused() {
    let refused = |edit: &dyn Fn(&mut Vec<u8>)| {
        let mut b = v2_bytes();
        edit(&mut b);
        reseal(&mut b);
        GainTable::<4>::decode(&b)
    };
    assert_eq!(refused(&|b| b[72] = 4), Err(TableError::InvalidRule));
    assert_eq!(refused(&|b| b[73] = 0), Err(TableError::InvalidRule));
    assert_eq!(
        refused(&|b| put_f32(b, 76, 1.5)),
        Err(TableError::InvalidRule)
    );
    assert_eq!(
        refused(&|b| put_f32(b, 88, 0.01)),
        Err(TableError::InvalidRule)
    ); // falls
    assert_eq!(
        refused(&|b| put_f32(b, 144, 0.99)),
        Err(TableError::InvalidRule)
    );
    assert_eq!(
        refused(&|b| put_f32(b, 100, f32::NAN)),
        Err(TableError::NonFinite { offset: 100 })
    );
    // The rule needs T ≥ 32.
    assert_eq!(
        refused(&|b| b[68..72].copy_from_slice(&31u32.to_le_bytes())),
        Err(TableError::InvalidRule)
    );
    let short = GainTable::<4>::new(
        1.0,
        OutputLimits::new(-20.0, 100.0).unwrap(),
        ParamRanges::PAPER,
        gains(4.56, 8.85, 5.90),
        SupervisorSettings {
            benchmark_mse: 15.0,
            lambda: 1.0,
            episode_len: 31,
        },
        &[TableEntry {
            schedule: 0.3,
            gains: gains(2.87, 12.92, 3.99),
        }],
    )
    .unwrap();
    assert_eq!(
        short.with_rule(combined_rule()),
        Err(TableError::InvalidRule)
    );
}

/// Every single-byte change of `b` is refused: the CRC-32 catches every
/// burst of up to 32 bits.
fn every_single_byte_change_is_refused(b: &[u8]) {
    for at in 0..b.len() {
        for value in 0..=255u8 {
            if value == b[at] {
                continue;
            }
            let mut changed = b.to_vec();
            changed[at] = value;
            assert!(GainTableView::new(&changed).is_err(), "byte {at} = {value}");
        }
    }
}

const FORM: ControllerSettings = ControllerSettings {
    setpoint_weight: 0.5,
    derivative_filter: 0.8,
};

fn v3_bytes() -> Vec<u8> {
    let t = table().with_controller(FORM).unwrap();
    let mut buffer = vec![0; t.encoded_len()];
    assert_eq!(t.encode(&mut buffer), Ok(buffer.len()));
    buffer
}

#[test]
fn a_table_of_another_controller_form_is_version_3_with_its_controller_block() {
    let b = v3_bytes();
    assert_eq!(u16::from_le_bytes([b[4], b[5]]), FORMAT_VERSION);
    assert_eq!(FORMAT_VERSION, 3);
    assert_eq!(CONTROLLER_BLOCK_LEN, 8);
    assert_eq!(
        b.len(),
        72 + RULE_BLOCK_LEN + CONTROLLER_BLOCK_LEN + 2 * 16 + 4
    );
    let f = |at: usize| f32::from_le_bytes(b[at..at + 4].try_into().unwrap());
    // The paper's rule in the rule block (code 0), then `b` and `τf`.
    assert_eq!(b[72], 0);
    assert_eq!((f(148), f(152)), (0.5, 0.8));
    assert_eq!([f(156), f(160)], [0.3, 2.87]); // the first entry
    let decoded = GainTable::<4>::decode(&b).unwrap();
    assert_eq!(decoded.controller(), FORM);
    assert_eq!(decoded.rule(), RuleSettings::PAPER);
    let view = GainTableView::new(&b).unwrap();
    assert_eq!((view.version(), view.controller()), (3, FORM));
    let config = view.pid_config().unwrap();
    assert_eq!(
        (config.setpoint_weight(), config.derivative_filter()),
        (0.5, 0.8)
    );
    // Readers of the paper's rule and older tables: the plain law.
    assert_eq!(
        GainTableView::paper(&b),
        Err(TableError::UnsupportedVersion(3))
    );
    assert_eq!(
        GainTableView::new(&bytes()).unwrap().controller(),
        ControllerSettings::PLAIN
    );
    assert_eq!(
        GainTableView::new(&v2_bytes()).unwrap().controller(),
        ControllerSettings::PLAIN
    );
    // Both a rule and a form.
    let both = table()
        .with_rule(combined_rule())
        .unwrap()
        .with_controller(FORM)
        .unwrap();
    let mut buffer = vec![0; both.encoded_len()];
    both.encode(&mut buffer).unwrap();
    assert_eq!(GainTable::<4>::decode(&buffer), Ok(both));
}

#[test]
fn a_controller_block_out_of_range_is_refused() {
    let refused = |edit: &dyn Fn(&mut Vec<u8>)| {
        let mut b = v3_bytes();
        edit(&mut b);
        reseal(&mut b);
        GainTable::<4>::decode(&b)
    };
    assert_eq!(
        refused(&|b| put_f32(b, 148, 1.01)),
        Err(TableError::InvalidController)
    );
    assert_eq!(
        refused(&|b| put_f32(b, 148, -0.01)),
        Err(TableError::InvalidController)
    );
    assert_eq!(
        refused(&|b| put_f32(b, 152, -1.0)),
        Err(TableError::InvalidController)
    );
    assert_eq!(
        refused(&|b| put_f32(b, 152, f32::INFINITY)),
        Err(TableError::NonFinite { offset: 152 })
    );
    assert_eq!(
        refused(&|b| put_f32(b, 148, 0.0))
            .unwrap()
            .controller()
            .setpoint_weight,
        0.0
    );
    for bad in [
        ControllerSettings {
            setpoint_weight: f32::NAN,
            ..FORM
        },
        ControllerSettings {
            setpoint_weight: 1.5,
            ..FORM
        },
        ControllerSettings {
            derivative_filter: -0.1,
            ..FORM
        },
        ControllerSettings {
            derivative_filter: f32::INFINITY,
            ..FORM
        },
    ] {
        assert_eq!(
            table().with_controller(bad),
            Err(TableError::InvalidController)
        );
    }
    // The plain form writes the version it had.
    assert_eq!(
        table()
            .with_controller(ControllerSettings::PLAIN)
            .unwrap()
            .version(),
        1
    );
}

#[test]
fn every_single_byte_change_of_a_version_2_table_is_refused() {
    every_single_byte_change_is_refused(&v2_bytes());
}

#[test]
fn every_single_byte_change_of_a_version_3_table_is_refused() {
    every_single_byte_change_is_refused(&v3_bytes());
}

#[test]
fn the_setpoint_weight_scales_the_setpoint_in_the_proportional_term_only() {
    use pid_core::{Pid, PidConfig};
    let plain = PidConfig::new(OutputLimits::new(-100.0, 100.0).unwrap(), 1.0).unwrap();
    let weighted = plain.with_setpoint_weight(0.25).unwrap();
    let g = gains(2.0, 4.0, 0.0);
    let (mut a, mut b) = (
        Pid::new(&plain, g).unwrap(),
        Pid::new(&weighted, g).unwrap(),
    );
    // r = 1, y = 0: P = 2·1 or 2·0.25; I = 0.5 in both.
    assert_eq!(a.update(1.0, 0.0), Ok(2.5));
    assert_eq!(b.update(1.0, 0.0), Ok(1.0));
    assert_eq!(a.integral(), b.integral());
    // y = r: the weighted law still pushes by Kp·(b − 1)·r.
    assert_eq!(b.update(1.0, 1.0), Ok(-1.5 + 0.5));
    // b = 1 is the plain law to the bit, sample after sample.
    let one = plain.with_setpoint_weight(1.0).unwrap();
    let (mut p, mut q) = (Pid::new(&plain, g).unwrap(), Pid::new(&one, g).unwrap());
    for k in 0..200 {
        let y = (k as f32 * 0.37).sin() * 3.0;
        assert_eq!(
            p.update(1.5, y).map(f32::to_bits),
            q.update(1.5, y).map(f32::to_bits)
        );
    }
    assert_eq!(
        plain.with_setpoint_weight(1.5),
        Err(ConfigError::AboveOne(pid_core::Param::SetpointWeight))
    );
    assert!(plain.with_setpoint_weight(f32::NAN).is_err());
}
