//! Continuous operation (SEMANTICS §5): firmware that runs for months
//! without episodes. The paper's per-episode cost only grows when no episode
//! restarts it; the forgetting cost settles, restarts at a setpoint change,
//! and still switches an unstable gain change.

use pid_core::{Gains, PidConfig};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;
use sim::{DiscretePlant, Plant, PlantModel, paper_baseline, paper_limits};
use supervisor_core::{
    AnyRule, Continuous, Divergence, Rule, RuleState, SupervisedPid, SupervisorConfig,
};

const SAMPLES: u32 = 1_000_000;
/// The forgetting cost's time constant: one paper episode.
const TIME_CONSTANT: u32 = 200;
/// Measurement noise: 2 % of the setpoint 7.5.
const NOISE: f32 = 0.15;
/// A constant load on the plant input (units of `u`).
const LOAD: f32 = 5.0;

/// Runs the paper's loop free for `samples` samples (no episode, setpoint
/// 7.5 throughout) with `gains` from sample `change` on; the first switch.
fn free_run<S: RuleState>(
    supervisor: &SupervisorConfig,
    samples: u32,
    change: Option<(u32, Gains)>,
) -> Option<u32> {
    let pid = PidConfig::new(paper_limits(sim::Case::Two), 1.0).unwrap();
    let mut c = SupervisedPid::<S>::with_rule_state(&pid, supervisor).unwrap();
    c.start_episode(paper_baseline()).unwrap();
    let mut plant: DiscretePlant<2, 16> = PlantModel::paper()
        .discretize(1.0)
        .unwrap()
        .plant()
        .unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    let noise = Normal::new(0.0, NOISE).unwrap();
    for n in 0..samples {
        if let Some((at, gains)) = change
            && n == at
        {
            c.set_gains(gains).unwrap();
        }
        let y = plant.output() + noise.sample(&mut rng);
        let u = c.update(7.5, y).unwrap_or_else(|fault| fault.output);
        if let Some(at) = c.record().switched_at {
            return Some(at);
        }
        plant.step(u + LOAD);
    }
    None
}

fn paper() -> SupervisorConfig {
    SupervisorConfig::new(paper_baseline(), 15.0, 1.0, 200).unwrap()
}

#[test]
fn the_papers_cost_switches_a_good_loop_that_runs_without_episodes() {
    // Σe²/T never restarts: the baseline's own step (10.6), the load's
    // transient and then the noise carry it past R_bmk (measured: sample
    // 12 858).
    let switched = free_run::<AnyRule>(&paper(), SAMPLES, None);
    assert!(switched.is_some_and(|n| n < SAMPLES), "{switched:?}");
}

#[test]
fn the_forgetting_cost_keeps_a_good_loop_for_a_million_samples() {
    for rule in [Rule::Paper, Rule::Divergence(Divergence::DEFAULT)] {
        let config = paper()
            .with_rule(rule)
            .unwrap()
            .with_forgetting(TIME_CONSTANT)
            .unwrap();
        assert_eq!(
            free_run::<Continuous>(&config, SAMPLES, None),
            None,
            "{rule:?}"
        );
    }
}

/// The numbers SEMANTICS §5 quotes: samples from an unstable gain change to
/// the switch, after 10⁵ good samples.
#[test]
fn an_unstable_gain_change_still_switches_within_a_few_hundred_samples() {
    let unstable = Gains::new(9.0, 3.0, 1.0).unwrap();
    let at = 100_000;
    for (rule, within) in [
        (Rule::Paper, 150),
        (Rule::Divergence(Divergence::DEFAULT), 150),
    ] {
        let config = paper()
            .with_rule(rule)
            .unwrap()
            .with_forgetting(TIME_CONSTANT)
            .unwrap();
        let switched = free_run::<Continuous>(&config, SAMPLES, Some((at, unstable)));
        let after = switched.map(|n| n - at);
        assert!(after.is_some_and(|d| d <= within), "{rule:?}: {after:?}");
    }
}

#[test]
fn the_cost_restarts_at_a_setpoint_change() {
    let config = paper().with_forgetting(TIME_CONSTANT).unwrap();
    let pid = PidConfig::new(paper_limits(sim::Case::Two), 1.0).unwrap();
    let mut c = SupervisedPid::<Continuous>::with_rule_state(&pid, &config).unwrap();
    c.start_episode(paper_baseline()).unwrap();
    for _ in 0..50 {
        c.update(7.5, 7.0).unwrap();
    }
    assert!(c.record().running_reward > 0.05);
    c.update(5.0, 5.0).unwrap();
    assert_eq!(c.record().running_reward, 0.0);
    // The paper's state refuses a forgetting cost.
    assert!(SupervisedPid::new(&pid, &config).is_err());
}
