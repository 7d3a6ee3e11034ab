//! Step tests: metrics by hand, the supervisor in the loop, noise and
//! disturbances.

use pid_core::{Gains, OutputLimits, PidConfig};
use sim::{
    Benchmark, Case, DiscretePlant, LoadDisturbance, LoopSetup, Metrics, Noise, Simulator,
    StepTest, paper_baseline, run_step_test,
};
use supervisor_core::{SupervisedPid, SupervisorConfig};

/// `y_{n+1} = u_n` with `u = 0.5·e`, `r = 1`: `y = 0, 0.5, 0.25, 0.375`,
/// errors `1, 0.5, 0.75, 0.625`.
#[test]
fn metrics_of_a_hand_computed_loop() {
    let mut plant = DiscretePlant::<1, 1>::new([[0.0]], [1.0], [1.0], 0).unwrap();
    let gains = Gains::new(0.5, 0.0, 0.0).unwrap();
    let pid = PidConfig::new(OutputLimits::new(-10.0, 10.0).unwrap(), 1.0).unwrap();
    let supervisor = SupervisorConfig::new(gains, 100.0, 1.0, 4).unwrap();
    let mut c = SupervisedPid::new(&pid, &supervisor).unwrap();
    let (mut y, mut u) = (Vec::new(), Vec::new());
    let test = StepTest {
        setpoint: 1.0,
        samples: 4,
    };
    let record = run_step_test(
        &mut plant,
        &mut c,
        test,
        None,
        || 0.0,
        |_, yn, un| {
            y.push(yn);
            u.push(un);
        },
    );
    assert_eq!(y, [0.0, 0.5, 0.25, 0.375]);
    assert_eq!(u, [0.5, 0.25, 0.375, 0.3125]);
    let mse = (1.0 + 0.25 + 0.5625 + 0.390625) / 4.0;
    assert_eq!(record.running_reward, mse);
    let m = Metrics::compute(&y, &u, 1.0, 1.0, record.running_reward);
    assert_eq!(m.ise, 4.0 * f64::from(mse));
    assert_eq!(m.iae, 2.875);
    assert_eq!(m.overshoot_pct, 0.0);
    assert_eq!(m.rise_time, None); // never reaches 90 %
    assert_eq!(m.settling_time, None);
    assert_eq!(m.peak_abs_u, 0.5);
    assert_eq!(m.max_y, 0.5);
}

#[test]
fn paper_baseline_episode() {
    let mut sim = Simulator::new(LoopSetup::paper(Case::Two)).unwrap();
    let e = sim.episode(paper_baseline());
    assert_eq!((e.y.len(), e.u.len()), (200, 200));
    assert_eq!(e.y[..11], [0.0; 11]); // dead time 10 s plus one sample of the ZOH
    assert!(e.metrics.mse < 15.0, "baseline MSE {}", e.metrics.mse);
    assert!(
        e.metrics.overshoot_pct > 50.0,
        "the baseline is only just stable"
    );
    assert_eq!(e.record.switched_at, None);
    assert_eq!(e.implemented, paper_baseline());
    assert_eq!(e.u[0], 4.56 * 7.5 + 4.56 / 8.85 * 7.5);
}

#[test]
fn the_supervisor_catches_an_unstable_proposal() {
    let unstable = Gains::new(9.0, 3.0, 1.0).unwrap();
    let mut supervised = Simulator::new(LoopSetup::paper(Case::Two)).unwrap();
    let mut free = Simulator::new(LoopSetup {
        supervised: false,
        ..LoopSetup::paper(Case::Two)
    })
    .unwrap();
    let caught = supervised.episode(unstable);
    let wild = free.episode(unstable);
    let at = caught.record.switched_at.expect("switches");
    assert_eq!(caught.implemented, paper_baseline());
    assert_eq!(caught.explored, unstable);
    assert!(caught.record.reward_at_switch.unwrap() > 15.0);
    assert_eq!(wild.record.switched_at, None);
    // Same loop until the switch, then the baseline takes over.
    assert_eq!(caught.y[..=at as usize], wild.y[..=at as usize]);
    assert!(caught.metrics.mse < wild.metrics.mse);
    assert!(wild.metrics.heuristic_unstable(7.5, 15.0));
}

#[test]
fn auto_benchmark_is_the_baseline_mse() {
    let sim = Simulator::new(LoopSetup {
        benchmark: Benchmark::BaselineTimes(1.0),
        ..LoopSetup::paper(Case::One)
    })
    .unwrap();
    let mut fixed = Simulator::new(LoopSetup::paper(Case::One)).unwrap();
    assert_eq!(
        sim.benchmark_mse(),
        fixed.episode(paper_baseline()).metrics.mse
    );
}

#[test]
fn noise_is_seeded() {
    let noisy = |seed| LoopSetup {
        noise: Some(Noise { std_dev: 0.2, seed }),
        ..LoopSetup::paper(Case::Two)
    };
    let run = |seed| {
        Simulator::new(noisy(seed))
            .unwrap()
            .episode(paper_baseline())
            .y
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
    let clean = Simulator::new(LoopSetup::paper(Case::Two))
        .unwrap()
        .episode(paper_baseline())
        .y;
    assert_ne!(run(7), clean);
    assert!(
        Simulator::new(LoopSetup {
            noise: Some(Noise {
                std_dev: f32::NAN,
                seed: 1
            }),
            ..LoopSetup::paper(Case::Two)
        })
        .is_err()
    );
}

#[test]
fn load_disturbance_is_rejected_by_the_integral() {
    let disturbed = LoopSetup {
        disturbance: Some(LoadDisturbance::step(100, -5.0)),
        ..LoopSetup::paper(Case::Two)
    };
    let gains = Gains::new(2.87, 12.92, 3.99).unwrap();
    let plain = Simulator::new(LoopSetup::paper(Case::Two))
        .unwrap()
        .episode(gains);
    let hit = Simulator::new(disturbed).unwrap().episode(gains);
    assert_eq!(plain.y[..=110], hit.y[..=110]); // reaches y after the dead time
    assert!(hit.y[115] < plain.y[115]);
    assert!(
        (hit.y[199] - 7.5).abs() < 0.2,
        "integral action restores the setpoint"
    );
}

#[test]
fn plant_gain_change_scales_the_response() {
    let mut sim = Simulator::new(LoopSetup {
        supervised: false,
        ..LoopSetup::paper(Case::Two)
    })
    .unwrap();
    let open_loop = Gains::new(0.0, 0.0, 0.0).unwrap();
    assert_eq!(sim.episode(open_loop).metrics.max_y, 0.0);
    sim.set_gain_factor(0.5 / 0.3).unwrap();
    let gains = Gains::new(2.87, 12.92, 3.99).unwrap();
    let faster = sim.episode(gains);
    let mut base = Simulator::new(LoopSetup {
        supervised: false,
        ..LoopSetup::paper(Case::Two)
    })
    .unwrap();
    assert!(faster.metrics.overshoot_pct > base.episode(gains).metrics.overshoot_pct);
}
