//! Stability criteria, maps, the optimum, and the classical rules against
//! the paper's digits.

use pid_core::Gains;
use sim::stability::{ClosedLoop, GridSpec, StabilityMap, is_schur_stable, spectral_radius};
use sim::{
    Case, LoopSetup, Simulator, Sopdt, classical_rules, gain_schedule, paper_baseline,
    refine_optimum,
};

fn paper_loop() -> ClosedLoop {
    ClosedLoop::new(sim::PlantModel::paper().discretize(1.0).as_ref().unwrap())
}

#[test]
fn schur_cohn_agrees_with_the_eigenvalues() {
    let lp = paper_loop();
    let case1 = GridSpec::paper().points(Case::One);
    let case2: Vec<Gains> = GridSpec::paper()
        .points(Case::Two)
        .into_iter()
        .step_by(97)
        .collect();
    let mut unstable = 0;
    for gains in case1.iter().chain(&case2) {
        let poly = lp.characteristic_polynomial(*gains);
        let rho = spectral_radius(&poly);
        assert_eq!(is_schur_stable(&poly), rho < 1.0, "{gains:?}: ρ = {rho}");
        unstable += usize::from(rho >= 1.0);
    }
    assert!(
        unstable > 1000 && unstable < 5000,
        "both kinds present: {unstable}"
    );
}

#[test]
fn baseline_is_only_just_stable() {
    let rho = paper_loop().spectral_radius(paper_baseline());
    assert!(rho > 0.985 && rho < 1.0, "ρ = {rho}");
}

#[test]
fn zero_integral_cancels_the_unobservable_mode() {
    // Pure P with a small gain is stable; with τI = 0 the constant integral
    // state is not reported as a marginal root at z = 1.
    let lp = paper_loop();
    assert!(!lp.is_unstable(Gains::new(1.0, 0.0, 0.0).unwrap()));
    assert!(!lp.is_unstable(Gains::new(0.0, 5.0, 0.0).unwrap()));
    assert!(lp.spectral_radius(Gains::new(1.0, 0.0, 0.0).unwrap()) < 1.0);
}

#[test]
fn case_one_map_reproduces_the_paper_picture() {
    let sim = Simulator::new(LoopSetup::paper(Case::One)).unwrap();
    let map = StabilityMap::compute(&sim, Case::One, &GridSpec::paper(), &Default::default());
    assert_eq!(map.points.len(), 3825);
    let summary = map.summary().unwrap();
    // The reference counts of docs/results/REPRODUCTION.md's maps, exactly.
    let count =
        |f: fn(&sim::stability::PointResult) -> bool| map.points.iter().filter(|p| f(p)).count();
    assert_eq!(count(|p| p.heuristic_unstable), 2535);
    assert_eq!(count(|p| p.exact_unstable), 2609);
    assert_eq!(summary.heuristic_unstable_fraction, 2535.0 / 3825.0);
    let best = summary.grid_best;
    assert!(!best.exact_unstable && !best.heuristic_unstable);

    // The optimum lies inside the stable region: it and all its grid
    // neighbours are stable by both criteria.
    let optimum = refine_optimum(
        &sim,
        Case::One,
        &GridSpec::paper(),
        &Default::default(),
        best.gains,
    );
    assert!(optimum.mse <= best.mse);
    let lp = ClosedLoop::new(sim.discrete_model());
    let rho = lp.spectral_radius(optimum.gains);
    let baseline_rho = lp.spectral_radius(Case::One.gains(4.56, 8.85, 0.0).unwrap());
    assert!(
        rho < baseline_rho,
        "optimum further inside than the baseline: ρ = {rho}, {optimum:?}"
    );
    let near = |p: &sim::stability::PointResult| {
        (p.gains.kp() - best.gains.kp()).abs() < 0.21
            && (p.gains.ti() - best.gains.ti()).abs() < 0.21
    };
    assert!(
        map.points
            .iter()
            .filter(|p| near(p))
            .all(|p| !p.exact_unstable && !p.heuristic_unstable)
    );

    // The baseline lies near the edge: stable (ρ ≈ 0.990), but Kp 14 % higher
    // (τI fixed; Case 1 couples τD = 2τI/3 ≈ 5.90) is unstable (ρ ≈ 1.004).
    let baseline = Case::One.gains(4.56, 8.85, 0.0).unwrap();
    assert!(!lp.is_unstable(baseline));
    assert!(lp.is_unstable(Case::One.gains(5.2, 8.85, 0.0).unwrap()));
}

#[test]
fn rules_reproduce_the_paper_gains() {
    let round =
        |v: f32, digits: i32| (f64::from(v) * 10f64.powi(digits)).round() / 10f64.powi(digits);
    let rules = classical_rules(&Sopdt::PAPER).unwrap();
    let get = |name: &str| rules.iter().find(|(n, _)| *n == name).unwrap().1;
    let g = get("imc_pid");
    assert_eq!(
        [round(g.kp(), 2), round(g.ti(), 2), round(g.td(), 2)],
        [3.08, 14.47, 3.55]
    );
    let g = get("imc_mac");
    assert_eq!(
        [round(g.kp(), 2), round(g.ti(), 2), round(g.td(), 2)],
        [2.87, 12.92, 3.99]
    );
    let g = get("closed_loop_specified");
    assert_eq!(
        [round(g.kp(), 3), round(g.ti(), 3), round(g.td(), 3)],
        [0.833, 5.0, 5.0]
    );
    // SIMC (τc = θ) in ideal form: Kc = 5/(0.3·20) = 0.833 series → 1.667, 10, 2.5.
    let g = get("simc");
    assert_eq!(
        [round(g.kp(), 3), round(g.ti(), 3), round(g.td(), 3)],
        [1.667, 10.0, 2.5]
    );
    // Ziegler–Nichols: the ultimate point satisfies the phase condition.
    let zn = get("ziegler_nichols");
    let pu = 8.0 * f64::from(zn.td());
    let w = 2.0 * std::f64::consts::PI / pu;
    assert!((w * 10.0 + 2.0 * (w * 5.0).atan() - std::f64::consts::PI).abs() < 1e-4);
    assert_eq!(
        Sopdt::from_model(&sim::PlantModel::paper()),
        Some(Sopdt::PAPER)
    );
}

#[test]
fn gain_schedule_interpolates_between_the_two_designs() {
    let table = gain_schedule(&Sopdt::PAPER, sim::paper_limits(Case::Two)).unwrap();
    let round2 = |v: f32| (f64::from(v) * 100.0).round() / 100.0;
    let at = |k| table.gains_at(k).unwrap();
    assert_eq!(
        [
            round2(at(0.3).kp()),
            round2(at(0.3).ti()),
            round2(at(0.3).td())
        ],
        [2.87, 12.92, 3.99]
    );
    assert_eq!(
        [
            round2(at(0.6).kp()),
            round2(at(0.6).ti()),
            round2(at(0.6).td())
        ],
        [1.44, 12.92, 3.99]
    );
    assert!((at(0.5).kp() - (2.8704 + 2.0 / 3.0 * (1.4352 - 2.8704))).abs() < 1e-3);
}

#[test]
fn reference_values_of_the_paper_loop() {
    // The numbers docs/results/REPRODUCTION.md rests on, to 1e-4.
    let close = |a: f32, b: f32| assert!((a - b).abs() < 1e-4, "{a} vs {b}");
    for (case, mse) in [(Case::One, 9.4058), (Case::Two, 10.6271)] {
        let mut sim = Simulator::new(LoopSetup::paper(case)).unwrap();
        close(sim.unsupervised_outcome(paper_baseline()).mse(), mse);
    }
    let mut sim = Simulator::new(LoopSetup::paper(Case::Two)).unwrap();
    let rules = classical_rules(&Sopdt::PAPER).unwrap();
    for (name, mse) in [
        ("imc_pid", 4.6709),
        ("imc_mac", 4.6971),
        ("closed_loop_specified", 6.1716),
    ] {
        let gains = rules.iter().find(|(n, _)| *n == name).unwrap().1;
        close(sim.unsupervised_outcome(gains).mse(), mse);
    }
}

/// Found by fuzzing: nalgebra's unbounded Schur iteration never returned on
/// a companion matrix holding NaN; a right-half-plane zero made the area
/// method's interval empty (a panic in `clamp`).
#[test]
fn degenerate_polynomials_and_plants_give_an_answer() {
    assert!(sim::stability::spectral_radius(&[f64::NAN, 1.0, 1.0]).is_nan());
    assert!(sim::stability::spectral_radius(&[1.0, f64::INFINITY, 1.0]).is_nan());
    assert!(sim::stability::spectral_radius(&[1.0, 3.4e300, 1e-300]).is_nan());
    // G(s) = (−10s² + 40s + 1)/(s + 1)³: −G'(0)/G(0) = −37 s, no residence time.
    let model = sim::PlantModel::rational(&[-10.0, 40.0, 1.0], &[1.0, 3.0, 3.0, 1.0], 0.0).unwrap();
    assert!(sim::Reduction::of(&model).is_none());
}

/// A loop's frequency response from two impulse responses, sharing no code
/// with [`ClosedLoop`]: the plant's from its state-space matrices
/// (`y_n = C A^{n−1−d} B`, in f64), the controller's from the core itself (a
/// `pid_core::Pid` fed a unit impulse on `y`, in f32), each summed at every
/// frequency of a uniform grid of `points` up to Nyquist. The controller's
/// impulse response does not decay (the integral), its first difference
/// does: `C = −Σ Δh_n z^{−n} / (1 − z^{−1})`.
fn swept_response(
    plant: &sim::DiscreteModel,
    gains: Gains,
    derivative_filter: f32,
    points: usize,
) -> Vec<(f64, nalgebra::Complex<f64>)> {
    use nalgebra::Complex;
    let (a, b, c) = (plant.a(), plant.b(), plant.c());
    let mut g = vec![0.0f64; plant.delay() + 1];
    let mut x = b.clone();
    while g.len() < 20_000 {
        let y = c.dot(&x);
        g.push(y);
        x = a * &x;
        if x.norm() < 1e-13 * b.norm() && g.len() > 50 {
            break;
        }
    }
    let config = pid_core::PidConfig::new(pid_core::OutputLimits::new(-1e30, 1e30).unwrap(), 1.0)
        .unwrap()
        .with_derivative_filter(derivative_filter)
        .unwrap();
    assert_eq!(plant.sample_time(), 1.0);
    let mut pid = pid_core::Pid::new(&config, gains).unwrap();
    // One sample at rest first: the core's first derivative is 0 (no
    // kick), not the difference from a measurement before the start.
    assert_eq!(pid.update(0.0, 0.0), Ok(0.0));
    let (mut h, mut previous) = (Vec::new(), 0.0f64);
    for n in 0..2_000 {
        let u = f64::from(pid.update(0.0, if n == 0 { 1.0 } else { 0.0 }).unwrap());
        h.push(u - previous);
        previous = u;
    }
    let dtft = |seq: &[f64], w: f64| -> Complex<f64> {
        let step = Complex::from_polar(1.0, -w);
        let mut phasor = Complex::new(1.0, 0.0);
        let mut sum = Complex::new(0.0, 0.0);
        for &v in seq {
            sum += phasor * v;
            phasor *= step;
        }
        sum
    };
    (1..=points)
        .map(|k| {
            let w = std::f64::consts::PI * k as f64 / points as f64;
            let controller = -dtft(&h, w) / (Complex::new(1.0, 0.0) - Complex::from_polar(1.0, -w));
            (w, controller * dtft(&g, w))
        })
        .collect()
}

/// `Ms`, the least phase margin (°) and the gain margin of a swept response.
fn swept_margins(response: &[(f64, nalgebra::Complex<f64>)]) -> (f64, f64, Option<f64>) {
    let ms = response
        .iter()
        .map(|(_, l)| 1.0 / (l + 1.0).norm())
        .fold(0.0, f64::max);
    let mut pm = f64::INFINITY;
    let mut gm: Option<f64> = None;
    for pair in response.windows(2) {
        let ((_, l0), (_, l1)) = (pair[0], pair[1]);
        if (l0.norm() - 1.0) * (l1.norm() - 1.0) <= 0.0 {
            let phase = (l0.arg() + std::f64::consts::PI).to_degrees();
            pm = pm.min(if phase > 180.0 { phase - 360.0 } else { phase });
        }
        if l0.im * l1.im <= 0.0 && l0.re < 0.0 {
            let margin = 1.0 / l0.norm();
            gm = Some(gm.map_or(margin, |g: f64| g.min(margin)));
        }
    }
    (ms, pm, gm)
}

#[test]
fn filtered_margins_agree_with_a_200_000_point_sweep_of_the_core_itself() {
    let plants = [
        sim::PlantModel::paper(),
        sim::PlantModel::fopdt(1.0, 10.0, 3.0).unwrap(),
        sim::PlantModel::sopdt(2.0, 8.0, 3.0, 1.5).unwrap(),
    ];
    let cases = [
        (Gains::new(1.0, 10.0, 5.0).unwrap(), 2.0),
        (Gains::new(2.0, 12.0, 3.0).unwrap(), 0.5),
        (Gains::new(1.2, 9.0, 2.0).unwrap(), 5.0),
    ];
    let mut checked = 0;
    for model in &plants {
        let plant = model.discretize(1.0).unwrap();
        for &(gains, tf) in &cases {
            let lp = ClosedLoop::with_derivative_filter(&plant, f64::from(tf));
            if lp.spectral_radius(gains) >= 1.0 {
                continue;
            }
            let m = lp.margins(gains);
            let (ms, pm, gm) = swept_margins(&swept_response(&plant, gains, tf, 200_000));
            let what = format!("{model:?} {gains:?} τf = {tf}");
            assert!(
                (m.max_sensitivity - ms).abs() < 1e-3 * ms,
                "{what}: Ms {} vs swept {ms}",
                m.max_sensitivity
            );
            let phase = m.phase_margin_deg.unwrap();
            assert!(
                (phase - pm).abs() < 0.05,
                "{what}: PM {phase} vs swept {pm}"
            );
            match (m.gain_margin, gm) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-3 * b, "{what}: GM {a} vs {b}"),
                (a, b) => assert_eq!(a.is_some(), b.is_some(), "{what}: GM {a:?} vs {b:?}"),
            }
            // The filter is in the loop: without it the same gains give
            // other margins (so this test sees a filter that is ignored).
            let plain = ClosedLoop::new(&plant).margins(gains);
            let moved = (plain.max_sensitivity / m.max_sensitivity - 1.0).abs() > 0.01
                || (plain.phase_margin_deg.unwrap() - phase).abs() > 0.5
                || plain
                    .gain_margin
                    .zip(m.gain_margin)
                    .is_some_and(|(a, b)| (a / b - 1.0).abs() > 0.01);
            assert!(moved, "{what}: the filter changes nothing");
            checked += 1;
            // Scaling the gains by the filtered GM puts a root of the
            // filtered polynomial on the unit circle.
            if let Some(k) = m.gain_margin {
                let scaled = Gains::new(gains.kp() * k as f32, gains.ti(), gains.td()).unwrap();
                let rho = lp.spectral_radius(scaled);
                assert!((rho - 1.0).abs() < 1e-4, "{what}: ρ at GM = {rho}");
            }
        }
    }
    assert!(checked >= 6, "only {checked} stable cases");
}
