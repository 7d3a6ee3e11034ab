//! What a gain set does all day, each figure checked by a second path that
//! shares no code with the one under test: the load step's integrated error
//! against the integral action's closed form, and the noise gain (a sum
//! over the unit circle) against the time-domain loop run with white noise.

use loop_file::{LoopFile, LoopKeys, PlantSpec};
use pid_core::Gains;
use sim::{Case, Noise};

fn fopdt_loop() -> loop_file::LoopDefinition {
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
    .resolve(Case::Two)
    .unwrap()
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
        // The same loop, long, with and without small noise: the outputs'
        // difference is the loop's answer to the noise alone (nothing
        // saturates at this size).
        let sigma = 1e-3f32;
        let mut quiet = definition.evaluation();
        quiet.setup.test.samples = 40_000;
        let mut noisy = quiet.clone();
        noisy.setup.noise = Some(Noise {
            std_dev: sigma,
            seed: 7,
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
        let measured = power.sqrt() / f64::from(sigma);
        assert!(
            (measured / predicted - 1.0).abs() < 0.05,
            "{gains:?}: predicted {predicted:.4}, measured {measured:.4}"
        );
    }
}
