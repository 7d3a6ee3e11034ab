//! The switch rules of SEMANTICS §5 on the supervisor alone, fed error
//! sequences: the paper's rule bit for bit under either rule state, the
//! trajectory's budget, the divergence detector, the last sample's blind
//! spot.

use pid_core::Gains;
use proptest::prelude::*;
use supervisor_core::{
    AnyRule, Divergence, PaperOnly, Rule, RuleState, SEGMENTS, Supervisor, SupervisorConfig,
    SupervisorError, Trajectory,
};

const LEN: u32 = 200;

fn config(rule: Rule) -> SupervisorConfig {
    let baseline = Gains::new(4.56, 8.85, 5.90).unwrap();
    SupervisorConfig::new(baseline, 15.0, 1.0, LEN)
        .unwrap()
        .with_rule(rule)
        .unwrap()
}

/// Feeds `errors` from the start of an episode; the sample of the switch.
fn run<S: RuleState>(config: &SupervisorConfig, errors: &[f32]) -> (Option<u32>, bool, f32) {
    let mut s: Supervisor<'_, S> = Supervisor::with_rule_state(config).unwrap();
    for &e in errors {
        s.check_before_control();
        s.record_error(e);
    }
    (s.switched_at(), s.failed(), s.running_reward())
}

/// The running cost at each segment end of `errors`, as the core sums it.
fn segment_costs(errors: &[f32]) -> [f32; SEGMENTS as usize] {
    let inverse = 1.0 / LEN as f32;
    let mut cost = [0.0; SEGMENTS as usize];
    let mut running = 0.0f32;
    for (n, e) in errors.iter().enumerate() {
        running += e * e * inverse;
        for (k, c) in cost.iter_mut().enumerate() {
            if n + 1 == (k + 1) * LEN as usize / SEGMENTS as usize {
                *c = running;
            }
        }
    }
    cost
}

/// A step response's error: dead time, then a decaying oscillation.
fn benchmark_errors() -> Vec<f32> {
    (0..LEN)
        .map(|n| {
            if n < 10 {
                7.5
            } else {
                let t = (n - 10) as f32;
                7.5 * 0.97f32.powf(t) * (0.25 * t).cos()
            }
        })
        .collect()
}

proptest! {
    /// `AnyRule` running the paper's rule is `PaperOnly`, bit for bit.
    #[test]
    fn any_rule_runs_the_papers_rule_exactly(errors in prop::collection::vec(-20.0f32..20.0, 1..400)) {
        let paper = config(Rule::Paper);
        prop_assert_eq!(run::<PaperOnly>(&paper, &errors), run::<AnyRule>(&paper, &errors));
    }

    /// The benchmark episode itself never exceeds its own trajectory's
    /// budget, whatever its shape, as long as `λ·R_bmk` is at least its cost.
    #[test]
    fn the_benchmark_never_switches_under_its_own_trajectory(
        errors in prop::collection::vec(-3.0f32..3.0, LEN as usize),
    ) {
        let cost = segment_costs(&errors);
        prop_assume!(cost[15] > 0.0 && cost[15] <= 15.0);
        let t = Trajectory::from_running_cost(cost).unwrap();
        let (switched, failed, _) = run::<AnyRule>(&config(Rule::Trajectory(t)), &errors);
        prop_assert_eq!(switched, None);
        prop_assert!(!failed);
    }

    /// Samples the rule state is not shown (faults, here while the check is
    /// off, so that they do not switch) leave it where zero errors would:
    /// the budget follows the sample count.
    #[test]
    fn faults_do_not_put_the_trajectory_behind(
        faults in 0usize..LEN as usize,
        errors in prop::collection::vec(-6.0f32..6.0, LEN as usize),
    ) {
        let t = Trajectory::from_running_cost(segment_costs(&benchmark_errors())).unwrap();
        let config = config(Rule::Combined(t, Divergence::DEFAULT));
        let run_after = |fault: bool| {
            let mut s: Supervisor<'_, AnyRule> = Supervisor::with_rule_state(&config).unwrap();
            s.set_enabled(false);
            for _ in 0..faults {
                if fault { s.record_fault() } else { s.record_error(0.0) }
            }
            s.set_enabled(true);
            let mut seen = Vec::new();
            for &e in &errors[faults..] {
                seen.push((s.check_before_control(), s.failed()));
                s.record_error(e);
            }
            (seen, s.switched_at())
        };
        prop_assert_eq!(run_after(true), run_after(false));
    }

    /// Noise below the floor never switches the divergence detector.
    #[test]
    fn noise_below_the_floor_does_not_count(seed in any::<u64>()) {
        let mut state = seed;
        let errors: Vec<f32> = (0..LEN).map(|_| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.6 // |e| ≤ 0.3: e² < 1 % of 15
        }).collect();
        let rule = Rule::Divergence(Divergence::DEFAULT);
        prop_assert_eq!(run::<AnyRule>(&config(rule), &errors).0, None);
    }
}

#[test]
fn a_loop_behind_the_benchmark_switches_earlier_than_the_papers_rule() {
    let t = Trajectory::from_running_cost(segment_costs(&benchmark_errors())).unwrap();
    let stuck = [7.5f32; LEN as usize]; // a loop that never responds
    let (paper, ..) = run::<AnyRule>(&config(Rule::Paper), &stuck);
    let (trajectory, ..) = run::<AnyRule>(&config(Rule::Trajectory(t)), &stuck);
    assert_eq!(paper, Some(54));
    assert!(trajectory.unwrap() < 54, "{trajectory:?}");
}

#[test]
fn a_sustained_oscillation_switches_the_divergence_detector_and_a_decaying_one_does_not() {
    let rule = Rule::Divergence(Divergence::DEFAULT);
    let wave = |growth: f32| -> Vec<f32> {
        (0..LEN)
            .map(|n| 2.0 * growth.powi(n as i32) * (0.3 * n as f32).sin())
            .collect()
    };
    // Amplitude 2: its running reward stays near 2 < 15 all episode.
    let (held, ..) = run::<AnyRule>(&config(rule), &wave(1.0));
    let (paper, ..) = run::<AnyRule>(&config(Rule::Paper), &wave(1.0));
    // Within four periods of 21 samples: four half-cycles that held, after
    // the first of each sign.
    assert!(held.is_some_and(|n| n < 84), "{held:?}");
    assert_eq!(paper, None);
    let (decaying, ..) = run::<AnyRule>(&config(rule), &wave(0.99));
    assert_eq!(decaying, None);
}

#[test]
fn an_episode_that_crosses_the_threshold_with_its_last_sample_is_failed() {
    // RR reaches 15 + 2.25/200 only with the last error: no check sees it.
    let mut errors = vec![(15.0f32 * 200.0 / 199.0).sqrt(); LEN as usize - 1];
    errors.push(1.5);
    let (switched, failed, rr) = run::<PaperOnly>(&config(Rule::Paper), &errors);
    assert_eq!(switched, None);
    assert!(rr > 15.0 && failed, "{rr}");
    let (_, failed_before_last, _) = run::<PaperOnly>(&config(Rule::Paper), &errors[..199]);
    assert!(!failed_before_last);
}

#[test]
fn a_paper_only_controller_refuses_other_rules() {
    let rule = config(Rule::Divergence(Divergence::DEFAULT));
    assert_eq!(
        Supervisor::new(&rule).err(),
        Some(SupervisorError::UnsupportedRule)
    );
    let t = Trajectory::from_running_cost(segment_costs(&benchmark_errors())).unwrap();
    let short = SupervisorConfig::new(Gains::new(1.0, 0.0, 0.0).unwrap(), 1.0, 1.0, 31).unwrap();
    assert_eq!(
        short.with_rule(Rule::Trajectory(t)),
        Err(SupervisorError::EpisodeTooShortForRule)
    );
}

#[test]
fn trajectories_and_detectors_are_checked() {
    let mut falling = [1.0f32; 16];
    falling[3] = 0.5;
    falling[2] = 0.9;
    assert!(Trajectory::new(falling).is_err());
    let mut rising: [f32; 16] = core::array::from_fn(|k| (k as f32 + 1.0) / 16.0);
    assert!(Trajectory::new(rising).is_ok());
    rising[15] = 0.99;
    assert!(Trajectory::new(rising).is_err());
    assert!(Trajectory::from_running_cost([f32::NAN; 16]).is_err());
    assert!(Divergence::new(4, 0.0, 0.01).is_err());
}

#[test]
fn a_version_2_table_configures_its_rule() {
    use pid_core::{
        GainTable, GainTableView, OutputLimits, ParamRanges, SupervisorSettings, TableEntry,
    };
    let trajectory = Trajectory::from_running_cost(segment_costs(&benchmark_errors())).unwrap();
    let rule = Rule::Combined(trajectory, Divergence::DEFAULT);
    let baseline = Gains::new(4.56, 8.85, 5.90).unwrap();
    let table = GainTable::<1>::new(
        1.0,
        OutputLimits::new(-20.0, 100.0).unwrap(),
        ParamRanges::PAPER,
        baseline,
        SupervisorSettings {
            benchmark_mse: 15.0,
            lambda: 1.0,
            episode_len: LEN,
        },
        &[TableEntry {
            schedule: 0.0,
            gains: baseline,
        }],
    )
    .unwrap()
    .with_rule(rule.settings())
    .unwrap();
    let mut bytes = vec![0; table.encoded_len()];
    table.encode(&mut bytes).unwrap();
    let config = SupervisorConfig::from_table(&GainTableView::new(&bytes).unwrap()).unwrap();
    assert_eq!(config.rule(), &rule);
    assert_eq!(config, self::config(rule));
    assert!(Supervisor::<AnyRule>::with_rule_state(&config).is_ok());
    assert_eq!(
        Supervisor::new(&config).err(),
        Some(SupervisorError::UnsupportedRule)
    );
}
