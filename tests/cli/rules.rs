//! `pidtune rules`: the classical tuning rules.

use super::json;

#[test]
fn rules_reproduce_the_paper_table() {
    let v = json(&["rules", "--json"]);
    let gains = |key: &str| {
        let g = &v[key];
        ["kp", "ti", "td"].map(|k| (g[k].as_f64().unwrap() * 100.0).round() / 100.0)
    };
    assert_eq!(gains("imc_pid"), [3.08, 14.47, 3.55]);
    assert_eq!(gains("imc_mac"), [2.87, 12.92, 3.99]);
    assert_eq!(gains("closed_loop_specified"), [0.83, 5.0, 5.0]);
    for key in ["imc_pid", "imc_mac", "closed_loop_specified"] {
        assert!(v[key]["mse"].as_f64().unwrap() > 4.0);
    }
}

#[test]
fn every_stable_rule_reports_its_load_iae_and_noise_gain() {
    // The paper's plant: the rules with derivative action reject the load
    // better and pass more noise than SIMC's PI, and a rule that is
    // unstable on the model reports neither.
    let v = json(&["rules", "--json"]);
    let rules = v.as_object().unwrap();
    for (name, rule) in rules {
        if rule["stable"].as_bool() == Some(true) {
            assert!(rule["load_iae"].as_f64().unwrap() > 0.0, "{name}: {rule}");
            assert!(rule["noise_gain"].as_f64().unwrap() > 0.0, "{name}: {rule}");
        } else {
            assert!(rule.get("load_iae").is_none(), "{name}: {rule}");
        }
    }
    let figure = |name: &str, key: &str| rules[name][key].as_f64().unwrap();
    assert!(figure("imc_pid", "load_iae") < figure("simc_pi", "load_iae"));
    assert!(figure("imc_pid", "noise_gain") > figure("simc_pi", "noise_gain"));
}
