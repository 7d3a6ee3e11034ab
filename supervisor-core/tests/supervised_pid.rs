//! SupervisedPid end to end, and the switch property of SEMANTICS §5.

use pid_core::{
    GainTable, Gains, OutputLimits, ParamRanges, PidConfig, SupervisorSettings, TableEntry,
    TableError,
};
use proptest::prelude::*;
use supervisor_core::{LoadError, SupervisedPid, SupervisorConfig, SupervisorError};

fn baseline() -> Gains {
    Gains::new(4.56, 8.85, 5.90).unwrap()
}

/// Configurations that outlive the test's controller.
fn controller(benchmark: f32, lambda: f32, len: u32) -> SupervisedPid<'static> {
    let pid = PidConfig::new(OutputLimits::new(-20.0, 100.0).unwrap(), 1.0).unwrap();
    let supervisor = SupervisorConfig::new(baseline(), benchmark, lambda, len).unwrap();
    SupervisedPid::new(Box::leak(Box::new(pid)), Box::leak(Box::new(supervisor))).unwrap()
}

fn table_bytes(sample_time: f32) -> Vec<u8> {
    let table = GainTable::<2>::new(
        sample_time,
        OutputLimits::new(-20.0, 100.0).unwrap(),
        ParamRanges::PAPER,
        baseline(),
        SupervisorSettings {
            benchmark_mse: 15.0,
            lambda: 1.0,
            episode_len: 200,
        },
        &[TableEntry {
            schedule: 0.3,
            gains: Gains::new(3.0, 10.0, 4.0).unwrap(),
        }],
    )
    .unwrap();
    let mut bytes = vec![0; table.encoded_len()];
    table.encode(&mut bytes).unwrap();
    bytes
}

#[test]
fn table_gains_go_into_service() {
    let mut c = controller(15.0, 1.0, 200);
    let gains = c.load_table(&table_bytes(1.0), 0.3).unwrap();
    assert_eq!(gains, Gains::new(3.0, 10.0, 4.0).unwrap());
    assert!(c.pid().runs(gains));
}

#[test]
fn refused_table_leaves_the_baseline_running() {
    let mut c = controller(15.0, 1.0, 200);
    c.start_episode(Gains::new(9.0, 1.0, 0.0).unwrap()).unwrap();
    let mut bytes = table_bytes(1.0);
    bytes[80] ^= 0x10;
    let refused = c.load_table(&bytes, 0.3);
    assert!(matches!(
        refused,
        Err(LoadError::Table(TableError::ChecksumMismatch { .. }))
    ));
    assert!(c.pid().runs(baseline()));
    assert!(c.update(7.5, 0.0).is_ok());

    let mismatch = c.load_table(&table_bytes(0.5), 0.3);
    assert_eq!(mismatch, Err(LoadError::SampleTimeMismatch));
    assert!(c.pid().runs(baseline()));
}

/// A table of another rule (version 2) needs a controller that can run
/// that rule: the paper-only controller refuses it and keeps its baseline;
/// one with every rule (`AnyRule`) takes its gains.
#[test]
fn a_paper_only_controller_refuses_a_table_of_another_rule() {
    use pid_core::{RuleKind, RuleSettings};
    use supervisor_core::AnyRule;
    let v1 = GainTable::<2>::decode(&table_bytes(1.0)).unwrap();
    let divergence = RuleSettings {
        kind: RuleKind::Divergence,
        ..RuleSettings::PAPER
    };
    let v2 = v1.with_rule(divergence).unwrap();
    let mut bytes = vec![0; v2.encoded_len()];
    v2.encode(&mut bytes).unwrap();

    let mut c = controller(15.0, 1.0, 200);
    c.start_episode(Gains::new(9.0, 1.0, 0.0).unwrap()).unwrap();
    assert_eq!(
        c.load_table(&bytes, 0.3),
        Err(LoadError::Table(TableError::UnsupportedVersion(2)))
    );
    assert!(c.pid().runs(baseline()));

    let pid = PidConfig::new(OutputLimits::new(-20.0, 100.0).unwrap(), 1.0).unwrap();
    let supervisor = SupervisorConfig::new(baseline(), 15.0, 1.0, 200).unwrap();
    let mut any: SupervisedPid<'_, AnyRule> =
        SupervisedPid::with_rule_state(&pid, &supervisor).unwrap();
    assert_eq!(
        any.load_table(&bytes, 0.3),
        Ok(Gains::new(3.0, 10.0, 4.0).unwrap())
    );
}

/// An episode starts from rest, where there is no output to be bumpless
/// from: with a bumpless gain change configured, the first sample is the
/// law's, not the rest output held.
#[test]
fn an_episode_starts_fresh_under_a_bumpless_gain_change() {
    use pid_core::Pid;
    let pid = PidConfig::new(OutputLimits::new(-20.0, 100.0).unwrap(), 1.0)
        .unwrap()
        .with_bumpless_gain_change(true);
    let supervisor = SupervisorConfig::new(baseline(), 15.0, 1.0, 200).unwrap();
    let mut c = SupervisedPid::new(&pid, &supervisor).unwrap();
    let explored = Gains::new(3.0, 10.0, 4.0).unwrap();
    c.update(7.5, 1.0).unwrap();
    c.start_episode(explored).unwrap();
    let fresh = Pid::new(&pid, explored).unwrap().update(7.5, 0.0);
    assert_eq!(c.update(7.5, 0.0), fresh);
    assert_ne!(fresh, Ok(0.0));
}

#[test]
fn faulted_samples_add_nothing_to_the_running_reward() {
    let mut c = controller(15.0, 1.0, 200);
    c.update(7.5, 0.0).unwrap();
    let rr = c.record().running_reward;
    assert!(c.update(7.5, f32::NAN).is_err());
    let record = c.record();
    assert_eq!(record.running_reward, rr);
    assert_eq!((record.samples, record.faults), (2, 1));
}

#[test]
fn without_supervision_the_loop_never_switches() {
    let mut c = controller(0.001, 1.0, 200);
    c.set_supervision(false);
    c.start_episode(Gains::new(10.0, 1.0, 0.0).unwrap())
        .unwrap();
    for _ in 0..200 {
        c.update(7.5, 0.0).unwrap();
    }
    assert_eq!(c.record().switched_at, None);
    assert!(!c.pid().runs(baseline()));
}

#[test]
fn measured_benchmark_replaces_the_given_one() {
    let config = SupervisorConfig::new(baseline(), 15.0, 1.0, 4).unwrap();
    assert_eq!(
        config.with_benchmark(f32::NAN),
        Err(SupervisorError::InvalidBenchmark)
    );
    let measured = config.with_benchmark(0.5).unwrap();
    let pid = PidConfig::new(OutputLimits::new(-20.0, 100.0).unwrap(), 1.0).unwrap();
    let mut c = SupervisedPid::new(&pid, &measured).unwrap();
    c.start_episode(Gains::new(1.0, 0.0, 0.0).unwrap()).unwrap();
    // e = 1: RR grows by 1/4; RR_1 = 0.5 is not > 0.5, RR_2 = 0.75 is.
    for _ in 0..3 {
        c.update(1.0, 0.0).unwrap();
    }
    assert_eq!(c.record().switched_at, None);
    c.update(1.0, 0.0).unwrap();
    assert_eq!(c.record().switched_at, Some(3));
    assert_eq!(c.record().reward_at_switch, Some(0.75));
}

#[test]
fn a_new_episode_clears_the_latch() {
    let mut c = controller(0.01, 1.0, 200);
    let explored = Gains::new(2.0, 5.0, 1.0).unwrap();
    c.start_episode(explored).unwrap();
    for _ in 0..5 {
        c.update(7.5, 0.0).unwrap();
    }
    assert!(c.record().switched_at.is_some());
    c.start_episode(explored).unwrap();
    let record = c.record();
    assert_eq!(
        (record.switched_at, record.samples, record.running_reward),
        (None, 0, 0.0)
    );
    assert!(c.pid().runs(explored));
}

#[test]
fn a_fault_switches_to_the_baseline_before_the_next_sample() {
    let explored = Gains::new(2.0, 5.0, 1.0).unwrap();
    let mut c = controller(15.0, 1.0, 200);
    c.start_episode(explored).unwrap();
    c.update(7.5, 1.0).unwrap();
    assert!(c.update(7.5, f32::NAN).is_err());
    assert!(
        c.pid().runs(explored),
        "the switch comes before the next control"
    );
    c.update(7.5, 1.0).unwrap();
    let record = c.record();
    assert_eq!((record.switched_at, record.faults), (Some(2), 1));
    assert!(c.pid().runs(baseline()));
    // Without supervision a fault switches nothing.
    c.set_supervision(false);
    c.start_episode(explored).unwrap();
    assert!(c.update(7.5, f32::INFINITY).is_err());
    c.update(7.5, 1.0).unwrap();
    assert_eq!(c.record().switched_at, None);
    assert!(c.pid().runs(explored));
}

#[test]
fn a_loop_that_faults_every_sample_is_switched() {
    // Before: the running reward stayed 0, the episode reported MSE 0 and
    // the gains on trial ran it to the end.
    let mut c = controller(15.0, 1.0, 200);
    c.start_episode(Gains::new(9.0, 1.0, 0.0).unwrap()).unwrap();
    for _ in 0..200 {
        let _ = c.update(7.5, f32::NAN);
    }
    let record = c.record();
    assert_eq!((record.switched_at, record.faults), (Some(1), 200));
    assert!(c.pid().runs(baseline()));
}

#[test]
fn episodes_too_long_for_an_f32_running_reward_are_refused() {
    // T = 1e8 with e = 5: RR stalled at 8 (< λ·R_bmk = 15) where the true
    // value reaches 25.
    for len in [100_000_000, pid_core::MAX_EPISODE_LEN + 1] {
        assert_eq!(
            SupervisorConfig::new(baseline(), 15.0, 1.0, len).err(),
            Some(SupervisorError::InvalidEpisodeLength)
        );
    }
    let longest = SupervisorConfig::new(baseline(), 15.0, 1.0, pid_core::MAX_EPISODE_LEN);
    assert!(longest.is_ok());
    assert_eq!(
        SupervisorConfig::new(baseline(), 15.0, 1.0, 0).err(),
        Some(SupervisorError::InvalidEpisodeLength)
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    /// A table that passes its checks always gives a supervisor: the checks
    /// include every condition of `SupervisorConfig::new`.
    #[test]
    fn a_checked_table_always_builds_its_supervisor(
        benchmark_mse in prop_oneof![any::<f32>(), 0f32..1e3, Just(3e38f32)],
        lambda in prop_oneof![any::<f32>(), 1f32..4.0, Just(2.0f32)],
        episode_len in prop_oneof![any::<u32>(), 1u32..1000, Just(pid_core::MAX_EPISODE_LEN + 1)],
    ) {
        let settings = SupervisorSettings { benchmark_mse, lambda, episode_len };
        let table = GainTable::<1>::new(
            1.0,
            OutputLimits::new(-20.0, 100.0).unwrap(),
            ParamRanges::PAPER,
            baseline(),
            settings,
            &[TableEntry { schedule: 0.0, gains: baseline() }],
        );
        if let Ok(table) = table {
            let mut bytes = vec![0; table.encoded_len()];
            table.encode(&mut bytes).unwrap();
            let view = pid_core::GainTableView::new(&bytes).unwrap();
            prop_assert!(SupervisorConfig::from_table(&view).is_ok(), "{settings:?}");
        }
    }

    /// The switch happens at the first sample `n` with `RR_{n−1} > λ·R_bmk`,
    /// never before, and then the baseline runs to the end.
    #[test]
    fn switch_at_exactly_the_first_sample_past_the_threshold(
        errors in proptest::collection::vec(-10f32..10.0, 1..200),
        benchmark in 0.01f32..30.0,
        lambda in 1f32..3.0,
        len in 1u32..300,
        (kp, ti, td) in (0f32..10.0, 0f32..15.0, 0f32..10.0),
    ) {
        let explored = Gains::new(kp, ti, td).unwrap();
        let mut c = controller(benchmark, lambda, len);
        c.start_episode(explored).unwrap();
        let threshold = lambda * benchmark;
        let inverse_len = 1.0 / len as f32;
        let mut rr = 0.0f32;
        let mut expected = None;
        for (n, &e) in errors.iter().enumerate() {
            if expected.is_none() && rr > threshold {
                expected = Some(n as u32);
            }
            // r = 0, y = −e gives the supervisor exactly e.
            c.update(0.0, -e).unwrap();
            rr += e * e * inverse_len;
            let record = c.record();
            prop_assert_eq!(record.switched_at, expected);
            let active = if expected.is_some() { baseline() } else { explored };
            prop_assert!(c.pid().runs(active));
            prop_assert_eq!(record.running_reward, rr);
        }
    }
}
