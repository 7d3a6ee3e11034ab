//! Every command reads a loop file the same way: Case 2 unless `--case 1`
//! asks (the paper's loop keeps its documented Case 1 for `simulate` and
//! `map`), and `inspect` names the table's own format version.

use super::json;

#[test]
fn a_loop_file_with_three_ranges_is_case_2_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("loop.toml");
    // τD's range does not hold 2τI/3: a Case 1 loop would refuse it.
    std::fs::write(
        &config,
        "[plant]\nkind = \"fopdt\"\ngain = 2.0\ntime_constant = 10.0\ndead_time = 3.0\n\n\
         [loop]\nsample_time = 0.5\nsetpoint = 50.0\nu_limits = [0.0, 100.0]\n\n\
         [ranges]\nkp = [0.0, 4.0]\nti = [0.0, 40.0]\ntd = [0.0, 3.0]\n",
    )
    .unwrap();
    let config = config.to_str().unwrap();
    let sim = json(&["simulate", "--config", config, "--json"]);
    assert!(sim["spectral_radius"].as_f64().unwrap() < 1.0);
    let out = dir.path().join("map");
    let map = json(&[
        "map",
        "--config",
        config,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(map["case"], 2);
    // The paper's loop keeps Case 1 for map.
    let paper = dir.path().join("paper");
    let map = json(&["map", "--out", paper.to_str().unwrap(), "--json"]);
    assert_eq!(map["case"], 1);
}

#[test]
fn inspect_names_the_tables_own_version() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run = super::pidtune(&super::short_tune(&out, &[]));
    assert!(run.status.success());
    let table = out.join("gains.bin");
    let text =
        String::from_utf8(super::pidtune(&["inspect", table.to_str().unwrap()]).stdout).unwrap();
    // The paper's rule: a version 1 table.
    assert!(text.contains("gain table v1,"), "{text}");
}
