//! A model set — `[[plant.alternatives]]` and `[plant.uncertainty]` — is a
//! set of plants the record cannot tell apart: the robustness constraint,
//! the shield and the export hold on every one of them.

use super::{assert_refused, identify_heater, json, pidtune};
use std::path::Path;

const NOMINAL: &str =
    "[plant]\nkind = \"fopdt\"\ngain = 2.0\ntime_constant = 10.0\ndead_time = 1.0\n";
const LOOP: &str = "\n[loop]\nsample_time = 0.5\nsetpoint = 5.0\nu_limits = [0.0, 100.0]\n";
/// The same plant with four times the dead time: as plausible, here.
const ALTERNATIVE: &str = "\n[[plant.alternatives]]\nkind = \"fopdt\"\ngain = 2.0\ntime_constant = 10.0\ndead_time = 4.0\n";

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

fn tune(config: &str, out: &Path, extra: &[&str]) -> serde_json::Value {
    json(
        &[
            &[
                "tune",
                "--config",
                config,
                "--tuner",
                "safe-bo",
                "--out",
                out.to_str().unwrap(),
                "--json",
            ][..],
            extra,
        ]
        .concat(),
    )
}

#[test]
fn gains_are_certified_on_every_model_of_the_set() {
    let dir = tempfile::tempdir().unwrap();
    let alone = write(dir.path(), "alone.toml", &format!("{NOMINAL}{LOOP}"));
    let set = write(
        dir.path(),
        "set.toml",
        &format!("{NOMINAL}{ALTERNATIVE}{LOOP}"),
    );
    // Tuned on the nominal model alone, the gains are unstable on the
    // other plant of the set ...
    let nominal = tune(&alone, &dir.path().join("alone"), &[]);
    assert_eq!(nominal["exported"], true);
    assert!(nominal.get("robust").is_none());
    let f = &nominal["final"];
    let text = |v: &serde_json::Value| v.as_f64().unwrap().to_string();
    let on_set = json(&[
        "simulate",
        "--config",
        &set,
        "--kp",
        &text(&f["kp"]),
        "--ti",
        &text(&f["ti"]),
        "--td",
        &text(&f["td"]),
        "--json",
    ]);
    assert!(
        on_set["robust"]["worst_spectral_radius"].as_f64().unwrap() >= 1.0,
        "{}",
        on_set["robust"]
    );
    assert!(
        on_set["spectral_radius"].as_f64().unwrap() < 1.0,
        "stable on the nominal"
    );
    // ... tuned on the set, they hold Ms ≤ 2 on both, and are exported.
    let robust = tune(&set, &dir.path().join("set"), &[]);
    assert_eq!(robust["exported"], true, "{}", robust["not_exported"]);
    let r = &robust["robust"];
    assert_eq!(r["models"], 2);
    assert!(r["worst_spectral_radius"].as_f64().unwrap() < 1.0, "{r}");
    assert!(r["worst_ms"].as_f64().unwrap() <= 2.0 + 1e-3, "{r}");
    // Checked on the other plant as a loop of its own.
    let other = write(
        dir.path(),
        "other.toml",
        &format!(
            "{}{LOOP}",
            ALTERNATIVE.replace("[[plant.alternatives]]", "[plant]")
        ),
    );
    let g = &robust["final"];
    let there = json(&[
        "simulate",
        "--config",
        &other,
        "--kp",
        &text(&g["kp"]),
        "--ti",
        &text(&g["ti"]),
        "--td",
        &text(&g["td"]),
        "--json",
    ]);
    assert!(there["spectral_radius"].as_f64().unwrap() < 1.0);
    assert!(there["margins"]["max_sensitivity"].as_f64().unwrap() <= 2.0 + 2e-2);
}

#[test]
fn without_a_bound_every_model_of_the_set_stays_stable() {
    let dir = tempfile::tempdir().unwrap();
    // No Ms bound, no shield, ranges that reach the nominal model's
    // aggressive optimum: stability (ρ < 1) is still required, on every
    // model of the set, so the tuner stops at the other plant's edge.
    let set = write(
        dir.path(),
        "set.toml",
        &format!(
            "{NOMINAL}{ALTERNATIVE}{LOOP}\n[tuning]\nmax_ms = inf\nshield = false\n\n\
             [baseline]\nkp = 0.5\nti = 8.0\ntd = 1.0\n\n\
             [ranges]\nkp = [0.0, 8.0]\nti = [0.0, 20.0]\ntd = [0.0, 5.0]\n"
        ),
    );
    let v = tune(&set, &dir.path().join("run"), &[]);
    assert_eq!(v["exported"], true, "{}", v["not_exported"]);
    let worst = v["robust"]["worst_spectral_radius"].as_f64().unwrap();
    assert!(worst < 1.0, "{worst}");
}

#[test]
fn model_set_keys_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    for (keys, says) in [
        (
            "[plant.uncertainty]\nlag = 0.1\n",
            "'plant.uncertainty.lag' does not apply",
        ),
        ("[plant.uncertainty]\ngain = 1.5\n", "must lie in [0, 1)"),
        (
            "[[plant.alternatives]]\nkind = \"fopdt\"\ngain = 2.0\ntime_constant = -1.0\n",
            "plant.alternatives[0]",
        ),
    ] {
        let config = write(dir.path(), "bad.toml", &format!("{NOMINAL}{keys}{LOOP}"));
        assert_refused(&["simulate", "--config", &config], says);
    }
    // A box of widths: 2³ corners, two interior points and the nominal.
    let boxed = write(
        dir.path(),
        "box.toml",
        &format!(
            "{NOMINAL}[plant.uncertainty]\ngain = 0.1\ntime_constant = 0.2\ndead_time = 0.3\n{LOOP}"
        ),
    );
    let v = json(&["simulate", "--config", &boxed, "--json"]);
    assert_eq!(v["robust"]["models"], 11);
    let text = String::from_utf8(pidtune(&["simulate", "--config", &boxed]).stdout).unwrap();
    assert!(
        text.contains("robustness over 11 models of the set"),
        "{text}"
    );
}

#[test]
fn identify_writes_the_model_set_it_found() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("heater.csv");
    std::fs::write(&log, super::real_logs::heater_log(800, 5)).unwrap();
    let out = dir.path().join("heater.loop.toml");
    let run = pidtune(&identify_heater(&log, &out, &[]));
    assert!(run.status.success());
    assert!(String::from_utf8_lossy(&run.stdout).contains("chose: model set: "));
    let written = std::fs::read_to_string(&out).unwrap();
    // The SOPDT at ±2σ along each of its four principal axes.
    assert_eq!(
        written.matches("along principal axis").count(),
        8,
        "{written}"
    );
    let v = json(&["simulate", "--config", out.to_str().unwrap(), "--json"]);
    assert!(
        v["robust"]["models"].as_u64().unwrap() >= 9,
        "{}",
        v["robust"]
    );
}

/// The lab record of "Safe when the model is wrong", as its logger wrote
/// it: the gains `tune` exports from the file `identify` writes are stable
/// with `Ms ≤ 2` on both the FOPDT and the SOPDT fitted to the record —
/// each scored as a loop of its own, which the tuner never ran.
#[test]
fn heater_gains_hold_on_both_fits_of_the_record() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("heater.csv");
    std::fs::write(&log, super::real_logs::heater_log(800, 3)).unwrap();
    let out = dir.path().join("heater.loop.toml");
    let identified = json(&identify_heater(&log, &out, &["--json"]));
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .contains("# fopdt fit, NRMSE"),
        "the FOPDT is in the set"
    );
    let tuned = tune(out.to_str().unwrap(), &dir.path().join("run"), &[]);
    assert_eq!(tuned["exported"], true, "{}", tuned["not_exported"]);
    let g = &tuned["final"];
    let text = |v: &serde_json::Value| v.as_f64().unwrap().to_string();
    for fit in identified["fits"].as_array().unwrap() {
        let plant = match fit["kind"].as_str().unwrap() {
            "fopdt" => format!(
                "[plant]\nkind = \"fopdt\"\ngain = {}\ntime_constant = {}\ndead_time = {}\n",
                fit["gain"], fit["time_constants"][0], fit["dead_time"]
            ),
            "sopdt" => format!(
                "[plant]\nkind = \"sopdt\"\ngain = {}\ntime_constants = [{}, {}]\ndead_time = {}\n",
                fit["gain"], fit["time_constants"][0], fit["time_constants"][1], fit["dead_time"]
            ),
            _ => continue,
        };
        let file = write(
            dir.path(),
            "fit.toml",
            &format!(
                "{plant}\n[loop]\nsample_time = 1.0\nsetpoint = 10.0\nu_limits = [0.0, 100.0]\n"
            ),
        );
        let v = json(&[
            "simulate",
            "--config",
            &file,
            "--kp",
            &text(&g["kp"]),
            "--ti",
            &text(&g["ti"]),
            "--td",
            &text(&g["td"]),
            "--json",
        ]);
        let (rho, ms) = (
            v["spectral_radius"].as_f64().unwrap(),
            v["margins"]["max_sensitivity"].as_f64().unwrap(),
        );
        assert!(
            rho < 1.0 && ms <= 2.0 + 1e-2,
            "{}: ρ {rho}, Ms {ms}",
            fit["kind"]
        );
    }
}

#[test]
fn rules_report_the_worst_case_over_the_set() {
    let dir = tempfile::tempdir().unwrap();
    let set = write(
        dir.path(),
        "set.toml",
        &format!("{NOMINAL}{ALTERNATIVE}{LOOP}"),
    );
    let rules = json(&["rules", "--config", &set, "--json"]);
    let amigo = &rules["amigo"];
    assert_eq!(amigo["robust"]["models"], 2, "{amigo}");
    let worst = amigo["robust"]["worst_spectral_radius"].as_f64().unwrap();
    assert_eq!(amigo["stable_on_set"], worst < 1.0);
    // The worst case is at least the nominal's.
    let nominal = amigo["margins"]["max_sensitivity"].as_f64().unwrap();
    assert!(amigo["robust"]["worst_ms"].as_f64().unwrap() >= nominal);
    let text = String::from_utf8(super::pidtune(&["rules", "--config", &set]).stdout).unwrap();
    assert!(text.contains("stable on set"), "{text}");
}

/// `R_bmk` holds on every model of the set: 1.5 × the baseline's largest
/// episode MSE over it, here the alternative's (its longer dead time costs
/// more), each measured by `simulate` on a loop of its own.
#[test]
fn r_bmk_is_set_by_the_baselines_worst_model() {
    let dir = tempfile::tempdir().unwrap();
    let set = write(
        dir.path(),
        "set.toml",
        &format!("{NOMINAL}{ALTERNATIVE}{LOOP}"),
    );
    let baseline = json(&["simulate", "--config", &set, "--json"]);
    let g = &baseline["implemented"];
    let samples = baseline["y"].as_array().unwrap().len().to_string();
    let alternative = write(
        dir.path(),
        "alternative.toml",
        &format!(
            "{}{LOOP}",
            ALTERNATIVE
                .replace("[[plant.alternatives]]", "[plant]")
                .trim_start()
        ),
    );
    let text = |v: &serde_json::Value| v.as_f64().unwrap().to_string();
    let on_alternative = json(&[
        "simulate",
        "--config",
        &alternative,
        "--kp",
        &text(&g["kp"]),
        "--ti",
        &text(&g["ti"]),
        "--td",
        &text(&g["td"]),
        "--samples",
        &samples,
        "--json",
    ]);
    let (nominal, other) = (
        baseline["mse"].as_f64().unwrap(),
        on_alternative["mse"].as_f64().unwrap(),
    );
    assert!(other > nominal, "{other} vs {nominal}");
    let r_bmk = baseline["r_bmk"].as_f64().unwrap();
    assert!(
        (r_bmk / (1.5 * other) - 1.0).abs() < 1e-5,
        "R_bmk {r_bmk}, alternative's MSE {other}"
    );
}

#[test]
fn map_reports_its_optimum_over_the_set() {
    let dir = tempfile::tempdir().unwrap();
    let set = write(
        dir.path(),
        "set.toml",
        &format!("{NOMINAL}{ALTERNATIVE}{LOOP}"),
    );
    let out = dir.path().join("map");
    let map = json(&[
        "map",
        "--config",
        &set,
        "--step",
        "0.5",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let r = &map["optimum_robust"];
    assert_eq!(r["models"], 2, "{map}");
    // The optimum is admissible on every model: Ms ≤ 2 and stable on both.
    assert!(r["worst_ms"].as_f64().unwrap() <= 2.0 + 1e-6, "{r}");
    assert!(r["worst_spectral_radius"].as_f64().unwrap() < 1.0, "{r}");
    assert_eq!(map["baseline_robust"]["models"], 2);
}
