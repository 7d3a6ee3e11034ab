//! Discretisation against closed-form values, and model validation.

use sim::{DiscretePlant, ModelError, PlantError, PlantModel};

#[test]
fn first_order_zoh_is_exact() {
    for (k, tau, dt) in [(2.0, 5.0, 1.0), (0.3, 0.7, 0.1), (-1.5, 12.0, 2.0)] {
        let d = PlantModel::fopdt(k, tau, 0.0)
            .unwrap()
            .discretize(dt)
            .unwrap();
        let a = (-dt / tau).exp();
        assert!((d.a()[(0, 0)] - a).abs() < 1e-12);
        // B·C is the pulse-transfer numerator b = K(1 − a).
        assert!((d.b()[0] * d.c()[0] - k * (1.0 - a)).abs() < 1e-12);
        let (num, den) = d.pulse_transfer();
        assert!((num[0] - k * (1.0 - a)).abs() < 1e-12);
        assert!((den[0] + a).abs() < 1e-12 && den[1] == 1.0);
    }
}

/// `K/(τs+1)²` under ZOH: `K[(1 − p − ap) z + p(p − 1 + a)] / (z − p)²`,
/// `a = Δt/τ`, `p = e^(−a)`.
#[test]
fn double_pole_zoh_matches_the_closed_form() {
    let (k, tau, dt) = (0.3, 5.0, 1.0);
    let d = PlantModel::paper().discretize(dt).unwrap();
    assert_eq!(d.delay(), 10);
    let (a, p) = (dt / tau, (-dt / tau).exp());
    let (num, den) = d.pulse_transfer();
    let expected_num = [k * p * (p - 1.0 + a), k * (1.0 - p - a * p)];
    let expected_den = [p * p, -2.0 * p, 1.0];
    for (got, want) in num.iter().zip(expected_num) {
        assert!(
            (got - want).abs() < 1e-12,
            "num {num:?} vs {expected_num:?}"
        );
    }
    for (got, want) in den.iter().zip(expected_den) {
        assert!(
            (got - want).abs() < 1e-12,
            "den {den:?} vs {expected_den:?}"
        );
    }
    // Static gain survives: G(1) = K.
    let g1 = num.iter().sum::<f64>() / den.iter().sum::<f64>();
    assert!((g1 - k).abs() < 1e-12);
}

#[test]
fn dead_time_delays_the_step_by_whole_samples() {
    let d = PlantModel::fopdt(1.0, 2.0, 3.0)
        .unwrap()
        .discretize(1.0)
        .unwrap();
    let mut plant: DiscretePlant<2, 8> = d.plant().unwrap();
    let mut y = Vec::new();
    for _ in 0..6 {
        y.push(plant.output());
        plant.step(1.0);
    }
    // Input at n = 0 reaches the state at n = 3, the output at n = 4.
    assert_eq!(&y[..4], &[0.0; 4]);
    let a = (-0.5f64).exp();
    assert!((f64::from(y[4]) - (1.0 - a)).abs() < 1e-6);
    plant.reset();
    assert_eq!(plant.output(), 0.0);
}

#[test]
fn zero_delay_uses_the_input_at_once() {
    let mut plant = DiscretePlant::<1, 1>::new([[0.0]], [1.0], [1.0], 0).unwrap();
    plant.step(3.0);
    assert_eq!(plant.output(), 3.0);
}

#[test]
fn bad_models_are_refused_with_a_reason() {
    assert_eq!(
        PlantModel::rational(&[1.0], &[f64::NAN, 1.0], 0.0),
        Err(ModelError::NonFinite("denominator coefficient"))
    );
    assert_eq!(
        PlantModel::rational(&[f64::INFINITY], &[1.0, 1.0], 0.0),
        Err(ModelError::NonFinite("numerator coefficient"))
    );
    assert_eq!(
        PlantModel::rational(&[1.0], &[0.0, 1.0], 0.0),
        Err(ModelError::ZeroLeadingCoefficient)
    );
    assert_eq!(
        PlantModel::rational(&[1.0, 2.0], &[1.0, 1.0], 0.0),
        Err(ModelError::NotStrictlyProper)
    );
    assert_eq!(
        PlantModel::fopdt(1.0, 1.0, -1.0),
        Err(ModelError::Negative("dead time"))
    );
    let m = PlantModel::fopdt(1.0, 1.0, 2.5).unwrap();
    assert_eq!(
        m.discretize(1.0),
        Err(ModelError::FractionalDelay { samples: 2.5 })
    );
    assert_eq!(m.discretize(0.0), Err(ModelError::NonPositiveSampleTime));
    assert_eq!(m.discretize(-1.0), Err(ModelError::NonPositiveSampleTime));
    assert!(m.discretize(0.5).is_ok());
    // Unstable denominators are allowed.
    assert!(
        PlantModel::rational(&[1.0], &[1.0, -1.0], 0.0)
            .unwrap()
            .discretize(1.0)
            .is_ok()
    );
    // Too long a delay for the fixed-size plant.
    let long = PlantModel::fopdt(1.0, 1.0, 300.0)
        .unwrap()
        .discretize(1.0)
        .unwrap();
    assert!(matches!(
        long.plant::<2, 128>(),
        Err(PlantError::DelayTooLong { .. })
    ));
    let third = PlantModel::rational(&[1.0], &[1.0, 3.0, 3.0, 1.0], 0.0).unwrap();
    assert!(matches!(
        third.discretize(1.0).unwrap().plant::<2, 128>(),
        Err(PlantError::OrderTooHigh {
            order: 3,
            capacity: 2
        })
    ));
}
