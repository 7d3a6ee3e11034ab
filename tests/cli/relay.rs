//! `pidtune relay`: the device's relay experiment on the loop's simulated
//! plant, against the sampled loop's exact ultimate point.

use super::{EXAMPLE_LOOPS, assert_refused, example, json, pidtune};

#[test]
fn every_example_loop_gets_its_ultimate_point_within_5_percent_with_noise() {
    for name in EXAMPLE_LOOPS {
        let config = example(name);
        let v = json(&[
            "relay",
            "--config",
            &config,
            "--noise-std",
            "0.02",
            "--seed",
            "4",
            "--json",
        ]);
        assert!(v["aborted"].is_null(), "{name}: {v}");
        for key in ["ku_error_pct", "pu_error_pct"] {
            let error = v[key].as_f64().unwrap();
            assert!(error.abs() <= 5.0, "{name}: {key} {error:+.2} %");
        }
        assert!(
            v["chosen"].as_str().unwrap().contains("holds the setpoint"),
            "{v}"
        );
        assert!(v["exact"]["ku"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn the_same_seed_gives_the_same_relay() {
    let config = example("sopdt");
    let run = || {
        pidtune(&[
            "relay",
            "--config",
            &config,
            "--noise-std",
            "0.05",
            "--seed",
            "9",
            "--json",
        ])
        .stdout
    };
    assert_eq!(run(), run());
}

#[test]
fn a_relay_that_cannot_run_is_refused_in_one_line() {
    let config = example("fopdt");
    assert_refused(
        &["relay", "--config", &config, "--amplitude", "1000"],
        "bias ± amplitude within loop.u_limits",
    );
    assert_refused(
        &["relay", "--config", &config, "--amplitude", "0"],
        "--amplitude must be > 0",
    );
    assert_refused(
        &["relay", "--config", &config, "--noise-std", "-1"],
        "--noise-std must be finite and ≥ 0",
    );
    // Refused before any connection is tried.
    assert_refused(
        &["relay", "--loop", "tcp:127.0.0.1:9", "--noise-std", "0.1"],
        "a device's measurements carry their own",
    );
    assert_refused(
        &["relay", "--loop", "plant:other.toml"],
        "the relay runs on the loop's model or a device",
    );
}

#[test]
fn the_summary_names_the_estimate_the_exact_point_and_the_choice() {
    let out = pidtune(&["relay", "--config", &example("integrating")]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("relay around u = "), "{text}");
    assert!(text.contains("Ku ") && text.contains("(exact "), "{text}");
}

#[test]
fn an_asymmetric_relay_gives_the_same_point_and_the_dead_time() {
    // The FOPDT example: a first-order lag with a dead time of 3 s, six
    // samples of 0.5 s, turns exactly that long after each switch.
    let config = example("fopdt");
    for asymmetry in ["0", "0.5", "-0.4"] {
        let v = json(&[
            "relay",
            "--config",
            &config,
            "--asymmetry",
            asymmetry,
            "--json",
        ]);
        assert!(v["aborted"].is_null(), "{asymmetry}: {v}");
        for key in ["ku_error_pct", "pu_error_pct"] {
            let error = v[key].as_f64().unwrap();
            assert!(error.abs() <= 5.0, "{asymmetry}: {key} {error:+.2} %");
        }
        let dead_time = v["measured"]["dead_time"].as_f64().unwrap();
        assert_eq!(
            dead_time,
            v["model_dead_time"].as_f64().unwrap(),
            "{asymmetry}: {v}"
        );
    }
    assert_refused(
        &["relay", "--config", &config, "--asymmetry", "1"],
        "asymmetry 1 must lie within (-1, 1)",
    );
}
