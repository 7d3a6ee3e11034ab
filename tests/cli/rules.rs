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
