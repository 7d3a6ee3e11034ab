//! `[controller]`: the setpoint weight changes the setpoint response only,
//! the derivative filter changes the loop (its margins, its noise gain), and
//! both reach the episodes and the gain table.

use loop_file::{ControllerKeys, Error, LoopFile, LoopKeys, PlantSpec, Reason, table::LoopTable};
use pid_core::{Gains, RuleSettings};
use sim::Case;

fn fopdt(controller: ControllerKeys) -> LoopFile {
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
        controller,
        ..LoopFile::default()
    }
}

fn weight(b: f32) -> ControllerKeys {
    ControllerKeys {
        setpoint_weight: Some(loop_file::FormValue::Fixed(b)),
        derivative_filter: None,
    }
}

fn filter(tf: f32) -> ControllerKeys {
    ControllerKeys {
        setpoint_weight: None,
        derivative_filter: Some(loop_file::FormValue::Fixed(tf)),
    }
}

#[test]
fn keys_out_of_range_are_named() {
    for (keys, key) in [
        (weight(1.5), "controller.setpoint_weight"),
        (weight(-0.1), "controller.setpoint_weight"),
        (weight(f32::NAN), "controller.setpoint_weight"),
        (filter(-1.0), "controller.derivative_filter"),
        (filter(f32::INFINITY), "controller.derivative_filter"),
    ] {
        match fopdt(keys).resolve(Case::Two) {
            Err(Error::Key(e)) => {
                assert_eq!(e.key, key);
                assert!(matches!(e.reason, Reason::OutOfRange { .. }), "{e:?}");
            }
            other => panic!("{keys:?}: expected a key error, got {other:?}"),
        }
    }
}

#[test]
fn the_setpoint_weight_cuts_the_overshoot_and_nothing_else() {
    let plain = fopdt(ControllerKeys::default()).resolve(Case::Two).unwrap();
    let weighted = fopdt(weight(0.4)).resolve(Case::Two).unwrap();
    // A fast PI: overshoots a setpoint step.
    let gains = Gains::new(1.5, 25.0, 0.0).unwrap();
    let step = |d: &loop_file::LoopDefinition| d.evaluation().simulator().unwrap().episode(gains);
    let (a, b) = (step(&plain).metrics, step(&weighted).metrics);
    assert!(a.overshoot_pct > 10.0, "the plain law overshoots: {a:?}");
    assert!(
        b.overshoot_pct < 0.5 * a.overshoot_pct,
        "{} vs {}",
        b.overshoot_pct,
        a.overshoot_pct
    );
    // The feedback path is the same: margins, noise, and the load step's
    // integrated error (`d·τI/Kp` by the integral action, either way).
    let (lp, lw) = (
        plain.closed_loop().unwrap(),
        weighted.closed_loop().unwrap(),
    );
    assert_eq!(lp.margins(gains), lw.margins(gains));
    assert_eq!(lp.noise_gain(gains), lw.noise_gain(gains));
    let (ra, rb) = (
        plain.load_response(gains).unwrap(),
        weighted.load_response(gains).unwrap(),
    );
    assert!((ra.integrated_error - rb.integrated_error).abs() < 1e-3 * ra.integrated_error.abs());
    assert!(
        (ra.iae - rb.iae).abs() < 0.01 * ra.iae,
        "{} vs {}",
        ra.iae,
        rb.iae
    );
}

#[test]
fn the_filter_is_in_the_loop_the_episodes_and_the_table() {
    let plain = fopdt(ControllerKeys::default()).resolve(Case::Two).unwrap();
    let filtered = fopdt(filter(2.0)).resolve(Case::Two).unwrap();
    let gains = Gains::new(1.2, 20.0, 4.0).unwrap();
    let (lp, lf) = (
        plain.closed_loop().unwrap(),
        filtered.closed_loop().unwrap(),
    );
    assert!((lf.filter_pole() - 2.0 / 3.0).abs() < 1e-12);
    assert!(lf.noise_gain(gains) < 0.5 * lp.noise_gain(gains));
    assert_ne!(lp.margins(gains), lf.margins(gains));
    // The episodes run the filtered law: the core's `D` of a measurement
    // change is spread over samples, so the outputs part from the second
    // sample on (the first has no derivative).
    let run = |d: &loop_file::LoopDefinition| d.evaluation().simulator().unwrap().episode(gains);
    let (ua, uf) = (run(&plain).u, run(&filtered).u);
    assert_eq!(ua[0], uf[0]);
    let first = ua.iter().zip(&uf).position(|(a, f)| a != f);
    assert!(first.is_some_and(|n| n < 20), "{first:?}");
    // The table states the form: version 3, and the core builds the same
    // controller from it.
    let table = LoopTable::new(&filtered, 1.0, RuleSettings::PAPER)
        .with_gains(gains)
        .unwrap();
    assert_eq!(table.version(), 3);
    assert_eq!(table.controller().derivative_filter, 2.0);
    assert_eq!(table.pid_config().unwrap().derivative_filter(), 2.0);
    let plain_table = LoopTable::new(&plain, 1.0, RuleSettings::PAPER)
        .with_gains(gains)
        .unwrap();
    assert_eq!(plain_table.version(), 1);
}

/// `[controller] … = "tuned"`: the episodes run the plain form, and
/// `tune_form` chooses for given gains the form of least cost, the filter
/// within the robustness constraint. Checked against a scan finer than the
/// choice's own grid: no `b` of 0, 0.025 … 1 and no `τf` of a fine log grid
/// costs less.
#[test]
fn a_tuned_form_is_the_least_cost_one_for_the_gains() {
    use loop_file::{FormValue, ObjectiveKeys, Tuned};
    let tuned = ControllerKeys {
        setpoint_weight: Some(FormValue::Tuned(Tuned::Tuned)),
        derivative_filter: Some(FormValue::Tuned(Tuned::Tuned)),
    };
    let file = LoopFile {
        objective: ObjectiveKeys {
            load: Some(3.0),
            effort: Some(0.2),
            ..Default::default()
        },
        ..fopdt(tuned)
    };
    let definition = file.resolve(Case::Two).unwrap();
    assert!(definition.tuned_form.any());
    assert_eq!(
        definition.setup.controller,
        pid_core::ControllerSettings::PLAIN,
        "episodes run the plain form while the tuner searches"
    );
    let gains = Gains::new(1.2, 20.0, 2.5).unwrap();
    let choice = definition.tune_form(gains).unwrap().expect("a tuned form");
    let cost = |settings: pid_core::ControllerSettings| {
        let mut d = definition.evaluation();
        d.setup.controller = settings;
        let mut sim = d.simulator().unwrap();
        let closed_loop = sim.closed_loop();
        (definition.robustness.admits(&closed_loop, gains)
            && closed_loop.worst_spectral_radius(definition.setup.baseline) < 1.0)
            .then(|| f64::from(sim.unsupervised_outcome(gains).mse()))
    };
    let chosen = cost(choice.settings).expect("the chosen form meets the constraint");
    assert!((chosen / choice.cost - 1.0).abs() < 1e-6);
    assert!(choice.cost <= choice.cost_tuned_with);
    let mut scanned = 0;
    for i in 0..=40 {
        let b = i as f32 / 40.0;
        for j in 0..=24 {
            // τf from 0 to 2τD on a log grid (and none).
            let tf = if j == 0 {
                0.0
            } else {
                2.0 * gains.td() * 10f32.powf(-2.0 * (24 - j) as f32 / 23.0)
            };
            let settings = pid_core::ControllerSettings {
                setpoint_weight: b,
                derivative_filter: tf,
            };
            if let Some(c) = cost(settings) {
                scanned += 1;
                assert!(
                    chosen <= c * (1.0 + 2e-3),
                    "b {b}, τf {tf}: {c} below the chosen {chosen} ({:?})",
                    choice.settings
                );
            }
        }
    }
    assert!(scanned > 100, "{scanned}");
    // The loop with the chosen form costs the gains what the choice saw.
    let deployed = definition.with_form(choice.settings).unwrap();
    let again = f64::from(
        deployed
            .evaluation()
            .simulator()
            .unwrap()
            .unsupervised_outcome(gains)
            .mse(),
    );
    assert!(
        (again / choice.cost - 1.0).abs() < 1e-6,
        "{again} {}",
        choice.cost
    );
    assert!(!deployed.tuned_form.any());
    // Nothing tuned: nothing chosen.
    let fixed = fopdt(weight(0.7)).resolve(Case::Two).unwrap();
    assert_eq!(fixed.tune_form(gains).unwrap(), None);
}
