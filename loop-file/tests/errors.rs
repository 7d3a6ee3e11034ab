//! A loop file that cannot be resolved says which key, why, and the limit it
//! broke, as values a caller can match on (and the message a user reads).

use loop_file::{Error, KeyError, LoopFile, LoopKeys, PlantSpec, Reason, SupervisorKeys};
use sim::Case;

fn fopdt() -> PlantSpec {
    PlantSpec::Fopdt {
        gain: 2.0,
        time_constant: 30.0,
        dead_time: 5.0,
    }
}

fn key_error(file: &LoopFile) -> KeyError {
    match file.resolve(Case::Two) {
        Err(Error::Key(e)) => e,
        other => panic!("expected a key error, got {other:?}"),
    }
}

#[test]
fn a_missing_key_is_named_with_what_needs_it() {
    let file = LoopFile {
        plant: Some(fopdt()),
        control: LoopKeys {
            setpoint: Some(1.0),
            u_limits: Some([0.0, 10.0]),
            ..LoopKeys::default()
        },
        ..LoopFile::default()
    };
    let e = key_error(&file);
    assert_eq!(e.key, "loop.sample_time");
    assert_eq!(e.reason, Reason::Required { with: "[plant]" });
    assert_eq!(
        e.to_string(),
        "key 'loop.sample_time' is required with [plant]"
    );
}

#[test]
fn a_value_out_of_range_carries_its_limit() {
    let file = LoopFile {
        supervisor: SupervisorKeys {
            lambda: Some(0.5),
            ..SupervisorKeys::default()
        },
        ..LoopFile::default()
    };
    let e = key_error(&file);
    assert_eq!(e.key, "supervisor.lambda");
    assert!(
        matches!(&e.reason, Reason::OutOfRange { limit, .. } if limit == "be ≥ 1"),
        "{e:?}"
    );
}

#[test]
fn keys_that_exclude_each_other_are_both_named() {
    let file = LoopFile {
        supervisor: SupervisorKeys {
            r_bmk: Some(1.0),
            r_bmk_factor: Some(2.0),
            ..SupervisorKeys::default()
        },
        ..LoopFile::default()
    };
    let e = key_error(&file);
    assert_eq!(
        e.reason,
        Reason::Excludes {
            other: "supervisor.r_bmk_factor"
        }
    );
    assert_eq!(
        e.to_string(),
        "keys 'supervisor.r_bmk' and 'supervisor.r_bmk_factor' exclude each other"
    );
}

#[test]
fn a_loop_that_cannot_run_is_not_a_key_error() {
    // Every key is fine; the plant needs u = 1/G(0)·r = 50 at rest, above
    // the limits.
    let file = LoopFile {
        plant: Some(fopdt()),
        control: LoopKeys {
            sample_time: Some(1.0),
            setpoint: Some(100.0),
            u_limits: Some([0.0, 10.0]),
            ..LoopKeys::default()
        },
        ..LoopFile::default()
    };
    let definition = file.resolve(Case::Two);
    let setup = match &definition {
        Ok(d) => d.setup.clone(),
        Err(e) => panic!("the loop resolves; only holding the setpoint fails: {e}"),
    };
    let e = loop_file::check_holds_setpoint(
        &PlantSpec::model(&fopdt()).unwrap(),
        setup.test.setpoint,
        setup.limits,
    )
    .unwrap_err();
    assert!(
        matches!(&e, Error::CannotHoldSetpoint { lo, hi, .. } if *lo == 0.0 && *hi == 10.0),
        "{e:?}"
    );
    assert!(e.to_string().contains("u = r/G(0) = 50"), "{e}");
}
