//! Real step-test logs go into `identify` as a data logger writes them:
//! named columns among others, a byte-order mark, CRLF, `;` with decimal
//! commas, a repeated time stamp, jittered time stamps, a step at the first
//! row, a quantised and drifting sensor. Each fallback is said on stdout;
//! what cannot be read is refused in one line naming the row and the fix.

use super::{arg, assert_refused, identify_heater, json, pidtune};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal, Uniform};
use serde_json::Value;

/// A lab heater's open-loop step as its logger writes it: `Time,Q1,Q2,T1,T2`,
/// the heater `Q1` at 50 % from the first row, `T1` from 21 °C through
/// `0.6 e^(−12s)/((160s + 1)(25s + 1))` (°C per %), quantised to 0.32 °C,
/// with noise σ 0.08 °C and a drift of 0.2 °C over the record; logged
/// about once a second: ±0.01 s jitter on a third of the rows, the first
/// row written twice.
pub(super) fn heater_log(rows: usize, seed: u64) -> String {
    let truth = sim::PlantModel::sopdt(0.6, 160.0, 25.0, 12.0).unwrap();
    let u = vec![50.0; rows];
    let response = sim::identify::response(&truth, 1.0, &u).unwrap();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.08).unwrap();
    let jitter = Uniform::new(-0.01, 0.01).unwrap();
    let coin = Uniform::new(0.0, 1.0).unwrap();
    let mut text = String::from("\u{feff}Time,Q1,Q2,T1,T2\r\n");
    for (n, level) in response.iter().enumerate() {
        let t = n as f64
            + if n > 0 && coin.sample(&mut rng) < 0.3 {
                jitter.sample(&mut rng)
            } else {
                0.0
            };
        let drift = 0.2 * n as f64 / rows as f64;
        let t1 = 21.0 + level + drift + noise.sample(&mut rng);
        let quantised = (t1 / 0.32).round() * 0.32;
        let row = format!("{t:.2},50.0,0.0,{quantised:.2},21.12\r\n");
        if n == 0 {
            // The logger's first row, twice: the heater already on.
            text.push_str(&row);
        }
        text.push_str(&row);
    }
    text
}

#[test]
fn a_heater_log_goes_in_as_the_logger_wrote_it() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("heater.csv");
    std::fs::write(&log, heater_log(800, 3)).unwrap();
    let out = dir.path().join("heater.loop.toml");
    let args = identify_heater(&log, &out, &[]);
    let run = pidtune(&args);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // Every fallback, said.
    for says in [
        "kept the later row",
        "resampled onto the even grid of Δt = 1 s",
        "taken as a step from 0 at the first row",
        "chose: model ",
    ] {
        assert!(stdout.contains(says), "{says}: {stdout}");
    }
    let v = json(&[&args[..], &["--json", "--replace"]].concat());
    assert_eq!(v["sample_time"], 1.0);
    assert_eq!(v["u_rest"], 0.0);
    assert_eq!(
        v["reading"]["columns"],
        serde_json::json!(["Time", "Q1", "T1"])
    );
    // Line 3 of the CRLF file: the first row's copy.
    assert_eq!(
        v["reading"]["repeated_time_kept_later"],
        serde_json::json!([3])
    );
    let moved = v["reading"]["resampled"]["rows_moved"].as_u64().unwrap();
    // A third of the rows jitter, about half of them by a written 0.01 s.
    assert!((60..300).contains(&moved), "{moved}");
    assert!(
        v["reading"]["resampled"]["largest_shift_s"]
            .as_f64()
            .unwrap()
            <= 0.0101
    );
    // The chosen fit has every parameter identified, and is near the heater.
    let chosen = v["fits"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["kind"] == v["chosen"])
        .unwrap();
    assert_eq!(chosen["not_identified"], serde_json::json!([]), "{chosen}");
    let gain = chosen["gain"].as_f64().unwrap();
    assert!((gain - 0.6).abs() < 0.06, "{chosen}");
    // The loop file it wrote runs.
    let sim = json(&["simulate", "--config", arg(&out), "--json"]);
    assert!(sim["spectral_radius"].as_f64().unwrap() < 1.0);
}

#[test]
fn separators_decimal_commas_and_column_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let truth = sim::PlantModel::fopdt(2.0, 10.0, 3.0).unwrap();
    let u: Vec<f64> = (0..300).map(|n| if n >= 5 { 1.0 } else { 0.0 }).collect();
    let y = sim::identify::response(&truth, 0.5, &u).unwrap();
    let write = |name: &str, sep: &str, comma: bool, header: &str| {
        let mut text = format!("{header}\n");
        for n in 0..u.len() {
            let number = |v: f64| {
                let s = format!("{v:.6}");
                if comma { s.replace('.', ",") } else { s }
            };
            text.push_str(&format!(
                "{}{sep}{}{sep}{}{sep}{}\n",
                number(n as f64 * 0.5),
                number(7.0),
                number(u[n]),
                number(y[n])
            ));
        }
        let file = dir.path().join(name);
        std::fs::write(&file, text).unwrap();
        file
    };
    let expect_gain = |v: &Value| {
        let gain = v["fits"][0]["gain"].as_f64().unwrap();
        assert!((gain - 2.0).abs() < 0.02, "{}", v["fits"][0]);
    };
    let semicolon = write("semicolon.csv", ";", true, "time;other;input;output");
    let v = json(&[
        "identify",
        arg(&semicolon),
        "--t",
        "1",
        "--u",
        "input",
        "--y",
        "4",
        "--setpoint",
        "1",
        "--json",
    ]);
    assert_eq!(v["reading"]["separator"], ";");
    assert_eq!(v["reading"]["decimal_comma"], true);
    expect_gain(&v);
    let tab = write("tab.csv", "\t", false, "T\tX\tU\tY");
    let v = json(&["identify", arg(&tab), "--setpoint", "1", "--json"]);
    assert_eq!(v["reading"]["separator"], "tab");
    assert_eq!(
        v["reading"]["columns"],
        serde_json::json!(["T", "U", "Y"]),
        "names match ignoring case"
    );
    expect_gain(&v);
    let fresh = dir.path().join("fresh.loop.toml");
    assert_refused(
        &["identify", arg(&tab), "--out", arg(&fresh), "--u", "Q1"],
        "no column 'Q1' (the header has T, X, U, Y): name one with --u NAME or --u NUMBER",
    );
    assert_refused(
        &["identify", arg(&tab), "--out", arg(&fresh), "--y", "9"],
        "no column number 9",
    );
    assert_refused(&["identify", arg(&tab), "--t", "0"], "numbered from 1");
    assert!(!fresh.exists());
}

#[test]
fn what_cannot_be_resampled_is_refused_naming_the_row_and_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let rows = |f: &dyn Fn(usize) -> f64| {
        let mut text = String::from("t,u,y\n");
        for n in 0..40 {
            text.push_str(&format!("{},{},{}\n", f(n), u8::from(n >= 3), n.min(20)));
        }
        text
    };
    let cases: [(&str, String, &str); 4] = [
        (
            "gap",
            rows(&|n| if n < 20 { n as f64 } else { n as f64 + 5.0 }),
            "line 22: t jumps by",
        ),
        (
            "jitter",
            rows(&|n| n as f64 + if n == 9 { 0.3 } else { 0.0 }),
            "line 11: t steps by",
        ),
        (
            "unsorted",
            rows(&|n| if n == 6 { 4.5 } else { n as f64 }),
            "line 8: t = 4.5 comes before the row above it",
        ),
        (
            "zero input",
            "t,u,y\n".to_string() + &(0..30).map(|n| format!("{n},0,{n}\n")).collect::<String>(),
            "u is 0 in every row",
        ),
    ];
    for (name, text, says) in cases {
        let file = dir.path().join(format!("{name}.csv"));
        std::fs::write(&file, text).unwrap();
        assert_refused(&["identify", arg(&file)], says);
        assert!(!dir.path().join(format!("{name}.loop.toml")).exists());
    }
    // Jitter within 10 % of the step is resampled, and said.
    let file = dir.path().join("small.csv");
    std::fs::write(
        &file,
        rows(&|n| n as f64 + if n % 4 == 1 { 0.05 } else { 0.0 }),
    )
    .unwrap();
    let run = pidtune(&["identify", arg(&file)]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        stdout.contains("10 rows moved, by at most 0.050 s"),
        "{stdout}"
    );
    // Without --setpoint and --u-limits: what was chosen, and why.
    assert!(
        stdout.contains("chose: setpoint 2.0000e0: a tenth of the output's range"),
        "{stdout}"
    );
    assert!(
        stdout.contains("chose: u_limits [0, 1] from rest"),
        "{stdout}"
    );
}
