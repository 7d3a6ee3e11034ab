//! What a gain set does all day, each figure checked by a second path that
//! shares no code with the one under test: the load step's integrated error
//! against the integral action's closed form, and the noise gain (a sum
//! over the unit circle) against the time-domain loop run with white noise.

use loop_file::{LoopFile, LoopKeys, PlantSpec};
use pid_core::Gains;
use sim::{Case, Noise};

fn fopdt_loop() -> loop_file::LoopDefinition {
    fopdt_file().resolve(Case::Two).unwrap()
}

fn fopdt_file() -> LoopFile {
    LoopFile {
        plant: Some(PlantSpec::Fopdt {
            gain: 2.0,
            time_constant: 30.0,
            dead_time: 5.0,
        }),
        control: LoopKeys {
            sample_time: Some(1.0),
            setpoint: Some(1.0),
            u_limits: Some([-10.0, 10.0]),
            ..LoopKeys::default()
        },
        ..LoopFile::default()
    }
}

#[test]
fn the_integrated_error_of_a_load_step_is_d_ti_over_kp() {
    let definition = fopdt_loop();
    for gains in [
        Gains::new(0.5, 30.0, 0.0).unwrap(),
        Gains::new(1.2, 20.0, 3.0).unwrap(),
        definition.setup.baseline,
    ] {
        let load = definition.load_response(gains).unwrap();
        // 10 % of the 20-wide output range, against the output.
        assert_eq!(load.magnitude, -2.0);
        let expected = 2.0 * f64::from(gains.ti()) / f64::from(gains.kp());
        assert!(
            (load.integrated_error / expected - 1.0).abs() < 1e-3,
            "{gains:?}: Σe Δt = {}, d τI/Kp = {expected}",
            load.integrated_error
        );
        assert!(load.iae >= load.integrated_error.abs() - 1e-9);
    }
}

#[test]
fn the_noise_gain_is_the_rms_of_u_per_unit_rms_of_measurement_noise() {
    let definition = fopdt_loop();
    let closed_loop = definition.closed_loop().unwrap();
    for gains in [
        Gains::new(0.5, 30.0, 0.0).unwrap(),
        Gains::new(1.0, 25.0, 4.0).unwrap(),
    ] {
        let predicted = closed_loop.noise_gain(gains);
        let measured = measured_noise_gain(&definition, gains, 7);
        assert!(
            (measured / predicted - 1.0).abs() < 0.05,
            "{gains:?}: predicted {predicted:.4}, measured {measured:.4}"
        );
    }
}

/// `[objective] load = w`: the episode is the step and then a 10 % load
/// step whose squared errors are weighed so that its cost is
/// `½·MSE_b·(MSE_step/MSE_b + w·MSE_load/MSE_load,b)` for every gain set,
/// saturating or not. Checked against the two parts run on their own (the
/// step alone, and `load_response`'s 10 % step scored here in f64), which
/// share the simulator but not the objective's arithmetic.
fn assert_the_episode_costs_the_weighted_sum_of_its_parts(file: LoopFile, w: f64, gains: &[Gains]) {
    let step = file.clone().resolve(Case::Two).unwrap();
    let weighted = LoopFile {
        objective: loop_file::ObjectiveKeys {
            setpoint: None,
            load: Some(w),
            effort: None,
        },
        ..file
    }
    .resolve(Case::Two)
    .unwrap();
    let o = weighted.objective.unwrap();
    assert_eq!(
        (o.setpoint, o.load, o.step_samples),
        (1.0, w, step.setup.test.samples)
    );
    assert_eq!(o.load_step, step.load_step());
    assert!((o.load_fraction - 0.1).abs() < 1e-6);
    assert_eq!(weighted.setup.test.samples, 2 * step.setup.test.samples);
    let t = step.setup.test.samples as usize;
    let r = f64::from(step.setup.test.setpoint);
    let load_mse = |gains: Gains| {
        let y = step.load_episode(gains).unwrap().y;
        y[t..]
            .iter()
            .map(|&v| (r - f64::from(v)).powi(2))
            .sum::<f64>()
            / t as f64
    };
    let step_mse = |gains: Gains| {
        f64::from(
            step.evaluation()
                .simulator()
                .unwrap()
                .unsupervised_outcome(gains)
                .mse(),
        )
    };
    let b = step.setup.baseline;
    let (step_b, load_b) = (step_mse(b), load_mse(b));
    assert!((o.baseline_step_mse / step_b - 1.0).abs() < 1e-9);
    assert!((o.baseline_load_mse / load_b - 1.0).abs() < 1e-9);
    for &gains in [b].iter().chain(gains) {
        let episode = f64::from(
            weighted
                .evaluation()
                .simulator()
                .unwrap()
                .unsupervised_outcome(gains)
                .mse(),
        );
        let expected = 0.5 * step_b * (step_mse(gains) / step_b + w * load_mse(gains) / load_b);
        assert!(
            (episode / expected - 1.0).abs() < 1e-3,
            "{gains:?}: episode cost {episode} vs the weighted parts {expected}"
        );
    }
    // The step-only view is the loop without the load part.
    assert_eq!(
        weighted.step_only().setup.test.samples,
        step.setup.test.samples
    );
    assert!(weighted.step_only().setup.disturbance.is_none());
}

#[test]
fn the_objective_episode_costs_the_weighted_sum_of_its_parts() {
    assert_the_episode_costs_the_weighted_sum_of_its_parts(
        fopdt_file(),
        2.0,
        &[
            Gains::new(0.5, 30.0, 0.0).unwrap(),
            Gains::new(1.2, 20.0, 3.0).unwrap(),
        ],
    );
    // A weight out of range is named.
    let bad = LoopFile {
        objective: loop_file::ObjectiveKeys {
            setpoint: Some(0.0),
            load: Some(1.0),
            effort: None,
        },
        ..fopdt_file()
    };
    match bad.resolve(Case::Two) {
        Err(loop_file::Error::Key(e)) => assert_eq!(e.key, "objective.setpoint"),
        other => panic!("{other:?}"),
    }
}

/// A heater that needs 40 of its 60 to hold the setpoint, whose step cost
/// is a long saturated rise: 300 times a 10 % load step's. Sizing the load
/// step by the weight asked for a step of 288 % of the range there; the
/// weighed load part holds it at 10 % with the parts' costs still summed
/// as weighed, the saturated rise and all.
fn heater_file(u_max: f32) -> LoopFile {
    LoopFile {
        plant: Some(PlantSpec::Fopdt {
            gain: 1.2,
            time_constant: 240.0,
            dead_time: 20.0,
        }),
        control: LoopKeys {
            sample_time: Some(2.0),
            setpoint: Some(48.0),
            u_limits: Some([0.0, u_max]),
            ..LoopKeys::default()
        },
        ..LoopFile::default()
    }
}

#[test]
fn a_saturating_loops_episode_costs_the_weighted_sum_of_its_parts() {
    assert_the_episode_costs_the_weighted_sum_of_its_parts(
        heater_file(60.0),
        1.0,
        &[
            Gains::new(0.5, 300.0, 0.0).unwrap(),
            Gains::new(3.0, 60.0, 5.0).unwrap(),
        ],
    );
}

/// A load step the actuator cannot cancel is refused: the heater's 10 %
/// step (4.4) against the 4 left above the 40 that hold its setpoint.
#[test]
fn a_load_step_the_actuator_cannot_meet_is_refused() {
    let heater = LoopFile {
        objective: loop_file::ObjectiveKeys {
            setpoint: None,
            load: Some(1.0),
            effort: None,
        },
        ..heater_file(44.0)
    };
    match heater.resolve(Case::Two) {
        Err(loop_file::Error::Key(e)) => {
            assert_eq!(e.key, "objective.load");
            let text = e.to_string();
            assert!(text.contains("no gain set could reject it"), "{text}");
            assert!(text.contains("widen loop.u_limits"), "{text}");
        }
        other => panic!("{other:?}"),
    }
}

/// `u`'s RMS per unit RMS of white measurement noise, measured in the time
/// domain: the same loop, long, with and without small noise (nothing
/// saturates at this size), the outputs' difference its answer to the
/// noise alone. Shares only the simulator with `ClosedLoop::noise_gain`.
fn measured_noise_gain(definition: &loop_file::LoopDefinition, gains: Gains, seed: u64) -> f64 {
    let sigma = 1e-3f32;
    let mut quiet = definition.evaluation().without_effort();
    quiet.setup.test.samples = 40_000;
    quiet.setup.disturbance = None;
    let mut noisy = quiet.clone();
    noisy.setup.noise = Some(Noise {
        std_dev: sigma,
        seed,
    });
    let u0 = quiet.simulator().unwrap().episode(gains).u;
    let u1 = noisy.simulator().unwrap().episode(gains).u;
    let skip = 2_000; // the start's transient of the filter
    let n = (u0.len() - skip) as f64;
    let power: f64 = u0[skip..]
        .iter()
        .zip(&u1[skip..])
        .map(|(a, b)| (f64::from(*b) - f64::from(*a)).powi(2))
        .sum::<f64>()
        / n;
    power.sqrt() / f64::from(sigma)
}

/// `[objective] effort = w`: every episode costs its MSE plus `γ·NG²`, `γ`
/// chosen so that the baseline's effort part is `w` times its step part.
/// The noise gains are measured here in the time domain, not taken from
/// the sum on the unit circle the objective uses.
#[test]
fn the_effort_part_is_the_noise_gain_squared_weighed_against_the_step() {
    let effort_file = |load: Option<f64>| LoopFile {
        objective: loop_file::ObjectiveKeys {
            load,
            effort: Some(0.5),
            ..Default::default()
        },
        ..fopdt_file()
    };
    for load in [None, Some(1.0)] {
        let with = effort_file(load).resolve(Case::Two).unwrap();
        let effort = with.effort.expect("an effort objective");
        let without = with.without_effort();
        let baseline = with.setup.baseline;
        // The baseline: its effort part is half its step part (the step part
        // of a 2T episode with the load step is half its step MSE).
        let step_part = match with.objective {
            None => f64::from(with.baseline_mse),
            Some(o) => 0.5 * o.baseline_step_mse,
        };
        let cost = |d: &loop_file::LoopDefinition, g: Gains| {
            f64::from(d.simulator().unwrap().unsupervised_outcome(g).mse())
        };
        let extra = cost(&with, baseline) - cost(&without, baseline);
        assert!(
            (extra / (0.5 * step_part) - 1.0).abs() < 1e-4,
            "{load:?}: the baseline's effort part {extra}, half its step part {step_part}"
        );
        let ng_b = measured_noise_gain(&with, baseline, 11);
        assert!(
            (ng_b / effort.baseline_noise_gain - 1.0).abs() < 0.05,
            "{ng_b} against {}",
            effort.baseline_noise_gain
        );
        for gains in [
            Gains::new(0.5, 30.0, 0.0).unwrap(),
            Gains::new(1.0, 25.0, 4.0).unwrap(),
        ] {
            let extra = cost(&with, gains) - cost(&without, gains);
            let ng = measured_noise_gain(&with, gains, 11);
            // γ·NG² = (w·c_b)·(NG/NG_b)²: the ratio of the parts is the
            // ratio of the measured noise powers.
            let expected = 0.5 * step_part * (ng / ng_b).powi(2);
            assert!(
                (extra / expected - 1.0).abs() < 0.1,
                "{load:?} {gains:?}: effort part {extra}, expected {expected}"
            );
            // A tuner learns from the same cost.
            let episode = with.simulator().unwrap().episode(gains);
            assert_eq!(
                episode.cost(),
                episode.record.running_reward + episode.effort
            );
            assert!((f64::from(episode.effort) - extra).abs() < 1e-3 * extra.max(1e-9));
        }
        // An unstable loop costs the cap: finite, above every stable gain
        // set's the cap admits.
        let unstable = Gains::new(9.0, 2.0, 0.0).unwrap();
        assert!(with.closed_loop().unwrap().spectral_radius(unstable) >= 1.0);
        let sim = with.simulator().unwrap();
        assert_eq!(
            sim.effort(unstable),
            effort.noise_power_weight * effort.noise_power_cap
        );
    }
    // A negative weight is named.
    let bad = LoopFile {
        objective: loop_file::ObjectiveKeys {
            effort: Some(-1.0),
            ..Default::default()
        },
        ..fopdt_file()
    };
    match bad.resolve(Case::Two) {
        Err(loop_file::Error::Key(e)) => assert_eq!(e.key, "objective.effort"),
        other => panic!("{other:?}"),
    }
}
