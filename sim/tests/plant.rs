//! Discretisation against closed-form values, and model validation.

use sim::{DiscretePlant, DynamicPlant, ModelError, Plant, PlantError, PlantModel};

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

/// `K(1 − e^{−(t−θ)/τ})` for `t > θ`: the exact FOPDT step response.
fn fopdt_step(k: f64, tau: f64, theta: f64, t: f64) -> f64 {
    if t <= theta {
        0.0
    } else {
        k * (1.0 - (-(t - theta) / tau).exp())
    }
}

#[test]
fn a_fractional_dead_time_is_exact_at_the_samples() {
    // A step held by the ZOH is a true step, so the sampled response of the
    // discretised model must equal the continuous one at every sample.
    for (theta, dt) in [(3.2, 0.5), (2.5, 1.0), (0.3, 1.0), (10.75, 0.5)] {
        let d = PlantModel::fopdt(2.0, 10.0, theta)
            .unwrap()
            .discretize(dt)
            .unwrap();
        assert_eq!(d.order(), 2, "θ = {theta}: one state for the early input");
        let (a, b, c) = (d.a(), d.b(), d.c());
        let mut x = nalgebra::DVector::<f64>::zeros(2);
        let mut line = vec![0.0; d.delay()];
        for n in 0..200 {
            let y = c.dot(&x);
            let t = n as f64 * dt;
            assert!(
                (y - fopdt_step(2.0, 10.0, theta, t)).abs() < 1e-12,
                "θ {theta}, Δt {dt}, n {n}: {y}"
            );
            line.push(1.0);
            let delayed = line.remove(0);
            x = a * &x + b * delayed;
        }
    }
}

#[test]
fn the_dynamic_plant_gives_the_fixed_plants_bits() {
    for model in [
        PlantModel::paper(),
        PlantModel::fopdt(2.0, 10.0, 3.2).unwrap(),
        PlantModel::integrating(1.0, 2.0, 1.0).unwrap(),
    ] {
        let d = model.discretize(1.0).unwrap();
        let mut fixed: DiscretePlant<2, 16> = d.plant().unwrap();
        let mut dynamic: DynamicPlant = d.dynamic_plant().unwrap();
        for n in 0..300 {
            assert_eq!(
                fixed.output().to_bits(),
                dynamic.output().to_bits(),
                "n {n}"
            );
            let u = ((n % 17) as f32 - 8.0) * 0.37;
            fixed.step(u);
            dynamic.step(u);
        }
    }
}

#[test]
fn long_delays_and_high_orders_run_on_the_host() {
    // (1 − s)/(s + 1)^8 with 1500 samples of dead time.
    let den = [1.0, 8.0, 28.0, 56.0, 70.0, 56.0, 28.0, 8.0, 1.0];
    let model = PlantModel::rational(&[-1.0, 1.0], &den, 1500.0).unwrap();
    let mut plant = model.discretize(1.0).unwrap().dynamic_plant().unwrap();
    let mut y = Vec::new();
    for _ in 0..1600 {
        y.push(plant.output());
        plant.step(1.0);
    }
    assert!(y[..1501].iter().all(|&v| v == 0.0));
    // The non-minimum-phase zero: the response starts the wrong way.
    assert!(y[1503] < 0.0);
    assert!((y[1599] - 1.0).abs() < 0.1, "{}", y[1599]);
    assert_eq!(
        PlantModel::rational(&[1.0], &[1.0; 18], 0.0),
        Err(ModelError::OrderTooHigh { order: 17 })
    );
}

#[test]
fn plant_kinds_build_the_expected_polynomials() {
    let s = PlantModel::oscillatory(2.0, 0.5, 0.2, 1.0).unwrap();
    assert_eq!(s.denominator(), &[4.0, 0.8, 1.0]);
    assert_eq!(s.static_gain(), 2.0);
    let i = PlantModel::integrating(1.0, 2.0, 1.0).unwrap();
    assert_eq!(
        (i.denominator(), i.integrators()),
        (&[2.0, 1.0, 0.0][..], 1)
    );
    assert_eq!(
        PlantModel::integrating(1.0, 0.0, 0.0)
            .unwrap()
            .denominator(),
        &[1.0, 0.0]
    );
    assert_eq!(
        PlantModel::fopdt(-2.0, 1.0, 0.0)
            .unwrap()
            .low_frequency_sign(),
        -1.0
    );
    assert!(
        PlantModel::rational(&[1.0], &[1.0, -1.0], 0.0)
            .unwrap()
            .poles()[0]
            .re
            > 0.0
    );
    assert_eq!(
        PlantModel::rational(&[0.0], &[1.0, 1.0], 0.0),
        Err(ModelError::ZeroGain)
    );
    assert_eq!(
        PlantModel::sopdt(1.0, 0.0, 1.0, 0.0),
        Err(ModelError::NotPositive("time constant"))
    );
    // Zero is not negative: the message says what is asked.
    assert_eq!(
        ModelError::NotPositive("time constant").to_string(),
        "time constant must be positive"
    );
}

/// Found by fuzzing the loop file: a denominator coefficient of 4.4e104
/// made the matrix exponential's squaring count overflow, and `simulate`
/// never returned. Refused at once now; a stiff but sane plant is not.
#[test]
fn a_plant_too_stiff_to_discretise_is_refused_at_once() {
    let absurd = PlantModel::rational(&[-0.1, 0.0], &[10.0, 3.0, -3.0, 4.4e104], 0.0).unwrap();
    let started = std::time::Instant::now();
    let refused = absurd.discretize(1.2).unwrap_err();
    assert!(
        matches!(refused, sim::ModelError::TooStiff { .. }),
        "{refused}"
    );
    assert!(refused.to_string().contains("too wide to discretise"));
    assert!(started.elapsed() < std::time::Duration::from_secs(1));
    // A parasitic pole a million times faster than the sample rate is fine.
    let stiff = PlantModel::rational(&[1.0], &[1e-6 * 10.0, 10.0 + 1e-6, 1.0], 0.0).unwrap();
    let model = stiff.discretize(1.0).unwrap();
    assert!(model.plant::<2, 4>().is_ok());
}
