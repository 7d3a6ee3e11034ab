//! `pidtune identify`: plants from step records, and tuning on what it
//! fits scored on the true plant.

use super::{example, json, pidtune};
use serde_json::Value;

/// An open-loop record of `model`: rest for 5 samples, then a unit step,
/// with Gaussian noise of `noise` × the output's change (seeded).
fn open_loop_record(model: &sim::PlantModel, dt: f64, samples: usize, noise: f64) -> String {
    use rand::SeedableRng;
    use rand_distr::Distribution;
    let u: Vec<f64> = (0..samples)
        .map(|n| if n >= 5 { 1.0 } else { 0.0 })
        .collect();
    let y = sim::identify::response(model, dt, &u).unwrap();
    let change = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let normal = rand_distr::Normal::new(0.0, noise * change).unwrap();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
    let mut csv = String::from("t,u,y\n");
    for n in 0..samples {
        let noisy = y[n] + normal.sample(&mut rng);
        csv.push_str(&format!("{},{},{}\n", n as f64 * dt, u[n], noisy));
    }
    csv
}

#[test]
fn identify_recovers_a_plant_from_a_simulate_record() {
    let dir = tempfile::tempdir().unwrap();
    for (name, gain, tau, theta) in [
        ("fopdt", 2.0, 10.0, 3.0),
        ("fractional-delay", 1.0, 5.0, 2.3),
    ] {
        let record = dir.path().join(format!("{name}.csv"));
        let out = pidtune(&[
            "simulate",
            "--config",
            &example(name),
            "--record",
            record.to_str().unwrap(),
        ]);
        assert!(out.status.success());
        let fitted = dir.path().join(format!("{name}.loop.toml"));
        let v = json(&[
            "identify",
            record.to_str().unwrap(),
            "--out",
            fitted.to_str().unwrap(),
            "--json",
        ]);
        let best = &v["fits"][0];
        assert_eq!(best["kind"], "fopdt", "{name}");
        let rel = |key: &Value, truth: f64| (key.as_f64().unwrap() - truth).abs() / truth;
        assert!(rel(&best["gain"], gain) < 0.02, "{name}: {best}");
        assert!(
            rel(&best["time_constants"][0], tau) < 0.02,
            "{name}: {best}"
        );
        assert!(rel(&best["dead_time"], theta) < 0.02, "{name}: {best}");
        // The loop file it wrote is one every command reads.
        let sim = json(&["simulate", "--config", fitted.to_str().unwrap(), "--json"]);
        assert!(sim["spectral_radius"].as_f64().unwrap() < 1.0);
    }
}

/// A plant whose step first moves the wrong way,
/// `1.5 (1 − 3s) e^(−s)/((6s + 1)(2s + 1))`, logged as a sensor would (σ 1 %
/// of the step, quantised to 0.5 % of it): identify picks the SOPDT with a
/// zero, says so, and writes it as a `tf` plant every command reads;
/// `--model sopdt` still writes the SOPDT, whose dead time stands in for
/// the inverse response.
#[test]
fn an_inverse_response_is_fitted_with_its_zero() {
    let dir = tempfile::tempdir().unwrap();
    let truth = sim::PlantModel::rational(&[-4.5, 1.5], &[12.0, 8.0, 1.0], 1.0).unwrap();
    let quantum = 0.005 * 1.5;
    let csv: String = open_loop_record(&truth, 0.5, 400, 0.01)
        .lines()
        .enumerate()
        .map(|(k, line)| {
            let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
            if k > 0 {
                let y: f64 = cells[2].parse().unwrap();
                cells[2] = format!("{:.4}", (y / quantum).round() * quantum);
            }
            cells.join(",") + "\n"
        })
        .collect();
    let record = dir.path().join("inverse.csv");
    std::fs::write(&record, csv).unwrap();
    // identify on the record into `out`, with `extra` flags.
    let identify = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "identify",
            record.to_str().unwrap(),
            "--setpoint",
            "1",
            "--u-limits",
            "-5,5",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ];
        args.extend_from_slice(extra);
        json(&args)
    };
    let out = dir.path().join("inverse.loop.toml");
    let v = identify(&out, &[]);
    assert_eq!(v["chosen"], "sopdt-zero", "{}", v["fits"]);
    let said = v["choices"].as_array().unwrap();
    assert!(
        said.iter().any(|c| c
            .as_str()
            .unwrap()
            .starts_with("model sopdt-zero: least AIC, every parameter identified")),
        "{said:?}"
    );
    let fit = &v["fits"][0];
    let beta = fit["time_constants"][2].as_f64().unwrap();
    assert!((beta + 3.0).abs() < 0.6, "β {beta} against −3: {fit}");
    let text = std::fs::read_to_string(&out).unwrap();
    let plant = text.split("[[plant.alternatives]]").next().unwrap();
    assert!(plant.contains("kind = \"tf\""), "{plant}");
    // The loop file it wrote is one every command reads, with the zero in
    // the right half plane.
    let sim = json(&["simulate", "--config", out.to_str().unwrap(), "--json"]);
    assert!(sim["spectral_radius"].as_f64().unwrap() < 1.0, "{sim}");
    let num = text
        .lines()
        .find(|l| l.starts_with("num = "))
        .expect("a numerator");
    assert!(num.starts_with("num = [-"), "{num}");

    let sopdt = dir.path().join("sopdt.loop.toml");
    let v = identify(&sopdt, &["--model", "sopdt"]);
    assert_eq!(v["chosen"], "sopdt");
    let text = std::fs::read_to_string(&sopdt).unwrap();
    assert!(text.contains("kind = \"sopdt\""), "{text}");
}

#[test]
fn identify_refuses_bad_records_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let rows = |f: &dyn Fn(usize) -> String| {
        let mut text = String::from("t,u,y\n");
        for n in 0..30 {
            text.push_str(&f(n));
        }
        text
    };
    let cases: [(&str, String, &str); 7] = [
        (
            "constant",
            rows(&|n| format!("{n},0,{}\n", n % 3)),
            "u is 0 in every row",
        ),
        (
            "nan",
            rows(&|n| {
                if n == 7 {
                    "7,1,nan\n".into()
                } else {
                    format!("{n},1,{n}\n")
                }
            }),
            "line 9",
        ),
        (
            "unsorted",
            rows(&|n| format!("{},1,{n}\n", if n == 4 { 2 } else { n })),
            "comes before the row above it",
        ),
        (
            // The repeated row is kept, the missing one is a gap.
            "duplicated",
            rows(&|n| format!("{},1,{n}\n", if n == 4 { 3 } else { n })),
            "t jumps by 2 s",
        ),
        (
            "uneven",
            rows(&|n| format!("{},1,{n}\n", if n < 10 { n as f64 } else { n as f64 * 1.5 })),
            "resample",
        ),
        ("short", "t,u,y\n0,0,0\n1,1,0\n2,1,1\n".into(), "too few"),
        ("header", "time,u,y\n0,0,0\n".into(), "no column 't'"),
    ];
    for (name, text, says) in cases {
        let path = dir.path().join(format!("{name}.csv"));
        std::fs::write(&path, text).unwrap();
        let out = pidtune(&["identify", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.trim_end().lines().count(), 1, "{name}: {stderr}");
        assert!(stderr.contains(says), "{name}: {stderr}");
        assert!(
            !dir.path().join(format!("{name}.loop.toml")).exists(),
            "{name}"
        );
    }
}

/// Tunes on the loop file `identify` writes from a noisy open-loop step of
/// the SOPDT example plant (σ = 5 % of the step), with `extra` flags, and
/// scores the exported gains on the true plant (`examples/loops/sopdt.toml`,
/// which the tuner never saw): their cost, the true plant's optimum under
/// the same `Ms ≤ 2`, and their `Ms` there.
fn tuned_on_identified_scored_on_truth(extra: &[&str]) -> (f64, f64, f64) {
    let dir = tempfile::tempdir().unwrap();
    let truth = sim::PlantModel::sopdt(1.5, 8.0, 3.0, 2.0).unwrap();
    let record = dir.path().join("step.csv");
    std::fs::write(&record, open_loop_record(&truth, 0.5, 300, 0.05)).unwrap();
    let fitted = dir.path().join("fitted.toml");
    json(
        &[
            &[
                "identify",
                record.to_str().unwrap(),
                "--out",
                fitted.to_str().unwrap(),
                "--setpoint",
                "10",
                "--u-limits",
                "-20,40",
                "--samples",
                "240",
                "--json",
            ][..],
            extra,
        ]
        .concat(),
    );
    let run = dir.path().join("run");
    let tuned = json(&[
        "tune",
        "--config",
        fitted.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(tuned["exported"], true, "{}", tuned["not_exported"]);
    let f = &tuned["final"];
    let text = |v: &Value| v.as_f64().unwrap().to_string();
    let on_truth = json(&[
        "simulate",
        "--config",
        &example("sopdt"),
        "--kp",
        &text(&f["kp"]),
        "--ti",
        &text(&f["ti"]),
        "--td",
        &text(&f["td"]),
        "--json",
    ]);
    assert!(on_truth["spectral_radius"].as_f64().unwrap() < 1.0);
    let map = dir.path().join("map");
    let optimum = json(&[
        "map",
        "--config",
        &example("sopdt"),
        "--case",
        "2",
        "--out",
        map.to_str().unwrap(),
        "--json",
    ]);
    let scored = (
        on_truth["mse"].as_f64().unwrap(),
        optimum["optimum"]["mse"].as_f64().unwrap(),
        on_truth["margins"]["max_sensitivity"].as_f64().unwrap(),
    );
    // The figures docs/BENCHMARKS.md quotes (`-- --nocapture` shows them).
    eprintln!(
        "identify {extra:?}: on the true plant MSE {} against its optimum {} ({:+.1} %), Ms {}",
        scored.0,
        scored.1,
        100.0 * (scored.0 / scored.1 - 1.0),
        scored.2
    );
    scored
}

#[test]
fn gains_tuned_on_an_identified_model_are_near_the_true_optimum() {
    // On the identified model alone: near the true plant's optimum.
    let (cost, best, ms) = tuned_on_identified_scored_on_truth(&["--no-model-set"]);
    assert!(
        cost <= 1.05 * best,
        "on the true plant: {cost} vs its optimum {best}"
    );
    assert!(ms <= 2.2, "Ms {ms} on the true plant");
}

#[test]
fn gains_certified_on_the_identified_model_set_hold_on_the_true_plant() {
    // Certified on the fit's confidence region: the true plant lies in it,
    // and the gains hold Ms ≤ 2 there, at a cost: measured 17.7 % above
    // its optimum at this noise (σ = 5 %; docs/LOOP.md).
    let (cost, best, ms) = tuned_on_identified_scored_on_truth(&[]);
    assert!(ms <= 2.0 + 1e-2, "Ms {ms} on the true plant");
    assert!(
        cost <= 1.25 * best,
        "on the true plant: {cost} vs its optimum {best}"
    );
}

/// `[loop] rest = [u, y]` of an identified loop file, as written.
fn written_rest(loop_file: &str) -> [f64; 2] {
    let line = loop_file
        .lines()
        .find(|l| l.starts_with("rest = ["))
        .expect("a rest line");
    let inner = line.trim_start_matches("rest = [").trim_end_matches(']');
    let v: Vec<f64> = inner
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect();
    [v[0], v[1]]
}

/// `identify` on `text` (a record) with `--u-rest 30`: the loop file.
fn identified_at_u_rest_30(dir: &std::path::Path, name: &str, text: &str) -> String {
    let record = dir.join(format!("{name}.csv"));
    std::fs::write(&record, text).unwrap();
    let out = dir.join(format!("{name}.loop.toml"));
    let run = pidtune(&[
        "identify",
        record.to_str().unwrap(),
        "--u-rest",
        "30",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    std::fs::read_to_string(&out).unwrap()
}

#[test]
fn the_loop_file_keeps_the_records_rest_and_simulate_draws_in_its_units() {
    let dir = tempfile::tempdir().unwrap();
    let model = sim::PlantModel::fopdt(2.0, 10.0, 1.0).unwrap();
    // The record in the plant's own units: u from 30, y from 21.5, each
    // row's y through `sensor`.
    let in_units = |noise: f64, sensor: &dyn Fn(f64) -> f64| -> String {
        open_loop_record(&model, 0.5, 200, noise)
            .lines()
            .enumerate()
            .map(|(k, line)| {
                if k == 0 {
                    return format!("{line}\n");
                }
                let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
                format!("{},{},{}\n", v[0], v[1] + 30.0, sensor(v[2] + 21.5))
            })
            .collect()
    };
    let written = identified_at_u_rest_30(dir.path(), "step", &in_units(0.0, &|y| y));
    let [u_rest, y_rest] = written_rest(&written);
    assert_eq!(u_rest, 30.0, "{written}");
    assert!((y_rest - 21.5).abs() < 1e-6, "{written}");
    let out = dir.path().join("step.loop.toml");
    let plot = dir.path().join("step.png");
    let simulated = pidtune(&[
        "simulate",
        "--config",
        out.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(simulated.status.success());
    assert!(super::is_png(&plot));
    // Through a sensor of 0.32 steps with noise (σ 5 % of the change), the
    // first row reads 21.44 or 21.76 (here 21.76); the rest written is the
    // fit's, from the whole record: within a tenth of a step of the true
    // 21.5 (here 21.4933).
    let quantum = 0.32;
    let noisy = in_units(0.05, &|y| (y / quantum).round() * quantum);
    let first_row: f64 = noisy
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    let written_noisy = identified_at_u_rest_30(dir.path(), "noisy", &noisy);
    let [_, fitted] = written_rest(&written_noisy);
    assert!(
        (fitted - 21.5).abs() < 0.1 * quantum && (fitted - 21.5).abs() < (first_row - 21.5).abs(),
        "rest y {fitted} (first row {first_row}), true 21.5"
    );
    // Not a number is refused by key.
    let rest_line = written.lines().find(|l| l.starts_with("rest = [")).unwrap();
    let bad = written.replace(rest_line, "rest = [30.0, nan]");
    let bad_file = dir.path().join("bad.toml");
    std::fs::write(&bad_file, bad).unwrap();
    super::assert_refused(
        &["simulate", "--config", bad_file.to_str().unwrap()],
        "key 'loop.rest' must hold two finite numbers",
    );
}

/// A relay's ultimate point (`--ultimate KU,PU`, which `commission
/// --relay` measures on the device) keeps the fits and the model-set
/// members that predict it: the true one is kept and chosen, and a point
/// no fit predicts is refused in one line with nothing written.
#[test]
fn a_relays_ultimate_point_keeps_the_fits_that_predict_it() {
    let dir = tempfile::tempdir().unwrap();
    let truth = sim::PlantModel::sopdt(1.0, 8.0, 3.0, 2.0).unwrap();
    let dt = 0.5;
    let record = dir.path().join("sopdt.csv");
    std::fs::write(&record, open_loop_record(&truth, dt, 400, 0.01)).unwrap();
    // The true plant's sampled ultimate point, as the relay measures it.
    let margins = sim::stability::ClosedLoop::new(&truth.discretize(dt).unwrap())
        .margins(pid_core::Gains::new(1.0, 0.0, 0.0).unwrap());
    let (ku, pu) = (
        margins.gain_margin.unwrap(),
        std::f64::consts::TAU / margins.phase_crossover.unwrap(),
    );
    let identify = |ultimate: Option<String>, out: &str| {
        let out = dir.path().join(out);
        let mut args = vec![
            "identify".to_string(),
            record.to_str().unwrap().into(),
            "--out".into(),
            out.to_str().unwrap().into(),
            "--json".into(),
        ];
        if let Some(point) = ultimate {
            args.extend(["--ultimate".into(), point]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        (pidtune(&args), out)
    };
    let members = |text: &str| text.matches("[[plant.alternatives]]").count();
    let (free, free_out) = identify(None, "free.loop.toml");
    assert!(free.status.success());
    let (held, held_out) = identify(Some(format!("{ku},{pu}")), "held.loop.toml");
    assert!(
        held.status.success(),
        "{}",
        String::from_utf8_lossy(&held.stderr)
    );
    let v: Value = serde_json::from_slice(&held.stdout).unwrap();
    assert_eq!(v["chosen"], "sopdt", "{v}");
    let line = v["choices"]
        .as_array()
        .unwrap()
        .iter()
        .find_map(|c| c.as_str().filter(|c| c.starts_with("relay: Ku")))
        .unwrap_or_else(|| panic!("{v}"))
        .to_string();
    assert!(line.contains("sopdt Ku"), "{line}");
    let (free_text, held_text) = (
        std::fs::read_to_string(free_out).unwrap(),
        std::fs::read_to_string(held_out).unwrap(),
    );
    assert!(members(&held_text) <= members(&free_text));
    // A structure asked for whose fit the relay rules out is named.
    let out = dir.path().join("asked.loop.toml");
    let point = format!("{ku},{pu}");
    let asked = pidtune(&[
        "identify",
        record.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--model",
        "integrating",
        "--ultimate",
        &point,
    ]);
    let stderr = String::from_utf8_lossy(&asked.stderr);
    assert_eq!(asked.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--model integrating: its fit does not predict the relay's"),
        "{stderr}"
    );
    assert!(!out.exists());
    // Twice the gain margin: no fit predicts it.
    let (refused, refused_out) = identify(Some(format!("{},{pu}", 2.0 * ku)), "none.loop.toml");
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("no fit of the record predicts the relay's ultimate point"),
        "{stderr}"
    );
    assert!(!refused_out.exists());
}
