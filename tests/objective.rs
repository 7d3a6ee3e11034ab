//! `[objective] load`: on every process of the benchmark suite, with
//! `load = 1` and `max_ms = 2`, the optimum of the episode that holds the
//! load step against SIMC PI and IMC PID with their `τc` chosen for
//! `Ms = 2` (so never at a smaller `Ms` than the tuned gains), and against
//! the step-only optimum under the same bound (issue "Tune for what the loop
//! does all day": ≥ 9 of 11 each). Every figure comes from `pidtune
//! tradeoff`'s computation, whose numbers `scripts/check-tradeoff` scores
//! again in NumPy in CI.

use sim::Case;
use trainer::app::suite::batch;
use trainer::app::tradeoff::tradeoff;

#[test]
fn a_load_weight_buys_load_rejection_for_little_step_cost_on_the_suite() {
    let mut beats_rules = 0;
    let mut near_step_optimum = 0;
    let mut rows = Vec::new();
    let processes = batch();
    for process in &processes {
        let file = process.loop_file();
        let step = file.resolve(Case::Two).unwrap();
        let loaded = loop_file::LoopFile {
            objective: loop_file::ObjectiveKeys {
                load: Some(1.0),
                ..Default::default()
            },
            ..file
        }
        .resolve(Case::Two);
        // A load step the actuator cannot cancel is refused: that process
        // would meet neither criterion.
        let loaded = match loaded {
            Ok(loaded) => loaded,
            Err(e) => {
                rows.push(format!("{:<18} refused: {e}", process.name));
                continue;
            }
        };
        let objective = loaded.objective.expect("a load weight makes an objective");
        assert_eq!(objective.step_samples * 2, loaded.setup.test.samples);
        let dir = tempfile::tempdir().unwrap();
        let report = tradeoff(&[(0.0, step), (1.0, loaded)], &[2.0], dir.path(), || {}).unwrap();
        let [alone, weighted] = &report.points[..] else {
            panic!("two points");
        };
        let (Some(alone_gains), Some(tuned)) = (alone.tuned, weighted.tuned) else {
            panic!("{}: no optimum under Ms ≤ 2", process.name);
        };
        let ms = tuned.scored.robustness.unwrap().margins.max_sensitivity;
        assert!(ms <= 2.0 * 1.001, "{}: Ms {ms}", process.name);
        let load = tuned.scored.load_iae.unwrap();
        let rules: Vec<f64> = [weighted.simc_pi, weighted.imc_pid]
            .iter()
            .flatten()
            .filter_map(|r| r.swept.scored.load_iae)
            .collect();
        let best_rule = rules.iter().copied().fold(f64::INFINITY, f64::min);
        let step_gap = f64::from(tuned.scored.mse) / f64::from(alone_gains.scored.mse) - 1.0;
        beats_rules += usize::from(load <= best_rule);
        near_step_optimum += usize::from(step_gap <= 0.10);
        rows.push(format!(
            "{:<18} load IAE {load:>8.3} (best rule at Ms 2: {best_rule:>8.3}), step cost {:+.1} % of the step-only optimum's, Ms {ms:.2}, load part weighed {:.3}",
            process.name,
            100.0 * step_gap,
            objective.load_part_weight
        ));
    }
    let n = processes.len();
    eprintln!("{}", rows.join("\n"));
    eprintln!(
        "load IAE ≤ the best rule's: {beats_rules}/{n}; step cost within 10 % of the step-only optimum: {near_step_optimum}/{n}"
    );
    assert!(beats_rules * 11 >= 9 * n, "load IAE: {beats_rules}/{n}");
    assert!(
        near_step_optimum * 11 >= 9 * n,
        "step cost: {near_step_optimum}/{n}"
    );
}

/// The saturating heater of `examples/loops/saturating-heater.toml`: its
/// step cost is nearly flat in `τI` (the rise is the actuator's), so on the
/// step alone DDPG's final `τI` over seeds 1–5 spread 43.8–139 s. With
/// `load = 1` the load step pins it: each tuner's final `τI` over the five
/// seeds spreads by at most 25 % (`(max − min)/min`; issue "Tune for what
/// the loop does all day"). Measured: DDPG 50.5–60.2 s (19 %), safe-bo
/// 32.8–39.8 s (21 %).
#[test]
fn a_load_weight_pins_the_saturating_heaters_integral_time() {
    use rayon::prelude::*;
    use trainer::app::tune::train_simulated;
    use trainer::config::TrainConfig;
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples/loops/saturating-heater.toml");
    let runs: Vec<(&str, u64)> = ["default", "safe-bo"]
        .into_iter()
        .flat_map(|preset| (1..=5).map(move |seed| (preset, seed)))
        .collect();
    let finals: Vec<(&str, f64)> = runs
        .par_iter()
        .map(|&(preset, seed)| {
            let mut config = TrainConfig::from_file(&file, preset, Case::Two).unwrap();
            config.seed = seed;
            let definition = config.loop_definition().unwrap();
            assert!(
                definition.objective.is_some(),
                "the example holds a load weight"
            );
            let training = train_simulated(&config, &definition, |_| {}).unwrap();
            (preset, f64::from(training.final_gains.ti()))
        })
        .collect();
    for preset in ["default", "safe-bo"] {
        let ti: Vec<f64> = finals
            .iter()
            .filter(|(p, _)| *p == preset)
            .map(|&(_, ti)| ti)
            .collect();
        let (low, high) = ti
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &t| (l.min(t), h.max(t)));
        let spread = (high - low) / low;
        eprintln!(
            "{preset}: final τI over seeds 1–5 {ti:.1?}: spread {:.0} %",
            100.0 * spread
        );
        assert!(spread <= 0.25, "{preset}: τI {ti:?} spreads {spread:.3}");
    }
}

/// `[objective] effort` trades the load rejection for less noise on the
/// actuator: on the saturating heater (`load = 1`, `Ms ≤ 2`), the optimum
/// with `effort = 1` amplifies the measurement noise a third as much or
/// less, rejects the load worse, and its gains cost less on that objective
/// than the load-only optimum's: the optimiser sees the effort part.
#[test]
fn an_effort_weight_cuts_the_heaters_noise_gain() {
    use trainer::config::TrainConfig;
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples/loops/saturating-heater.toml");
    let loaded = TrainConfig::from_file(&file, "default", Case::Two)
        .unwrap()
        .loop_file();
    let with_effort = loop_file::LoopFile {
        objective: loop_file::ObjectiveKeys {
            effort: Some(1.0),
            ..loaded.objective
        },
        ..loaded.clone()
    };
    let (loaded, with_effort) = (
        loaded.resolve(Case::Two).unwrap(),
        with_effort.resolve(Case::Two).unwrap(),
    );
    assert!(with_effort.effort.is_some());
    let dir = tempfile::tempdir().unwrap();
    let report = tradeoff(
        &[(1.0, loaded), (1.0, with_effort.clone())],
        &[2.0],
        dir.path(),
        || {},
    )
    .unwrap();
    let [plain, effort] = &report.points[..] else {
        panic!("two points");
    };
    let (Some(plain), Some(effort)) = (plain.tuned, effort.tuned) else {
        panic!("no optimum under Ms ≤ 2");
    };
    let noise = |s: &trainer::report::ScoredGains| s.noise_gain.unwrap();
    let load = |s: &trainer::report::ScoredGains| s.load_iae.unwrap();
    eprintln!(
        "load only: {:?} noise gain {:.2}, load IAE {:.2}; effort 1: {:?} noise gain {:.2}, load IAE {:.2}",
        plain.scored.gains,
        noise(&plain.scored),
        load(&plain.scored),
        effort.scored.gains,
        noise(&effort.scored),
        load(&effort.scored)
    );
    assert!(noise(&effort.scored) * 3.0 <= noise(&plain.scored));
    assert!(load(&effort.scored) > load(&plain.scored));
    let mut sim = with_effort.evaluation().simulator().unwrap();
    let mut cost = |g| sim.unsupervised_outcome(g).mse();
    let (at_effort, at_plain) = (cost(effort.scored.gains), cost(plain.scored.gains));
    assert!(at_effort < at_plain, "{at_effort} against {at_plain}");
}
