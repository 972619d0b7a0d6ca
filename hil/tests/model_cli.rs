//! `hil model derivs` and `hil model trim` as a user runs them: output and exit codes.

use std::process::{Command, Output};

fn hil(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hil"))
        .args(args)
        .output()
        .expect("run hil")
}

const CHECK_STATE: &str = "500,0.5,-0.2,-1,1,-1,0.7,-0.8,0.9,1000,900,10000,90";
const CHECK_CONTROL: &str = "0.9,20,-15,-20";
const PUBLISHED: [f64; 13] = [
    -75.23724, -0.8813491, -0.4759990, 2.505734, 0.3250820, 2.145926, 12.62679, 0.9649671,
    0.5809759, 342.4439, -266.7707, 248.1241, -58.68999,
];

#[test]
fn derivs_prints_the_published_check_case() {
    let out = hil(&[
        "model",
        "derivs",
        "--state",
        CHECK_STATE,
        "--control",
        CHECK_CONTROL,
        "--xcg",
        "0.4",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let xdot: Vec<f64> = v["xdot"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(xdot.len(), 13);
    for (i, (got, want)) in xdot.iter().zip(PUBLISHED).enumerate() {
        assert!(
            ((got - want) / want).abs() < 1e-6,
            "state {i}: {got} vs {want}"
        );
    }
    // The table form prints the same numbers to the book's seven digits (within one unit
    // of the last digit, since the book rounded its own computation).
    let out = hil(&[
        "model",
        "derivs",
        "--state",
        CHECK_STATE,
        "--control",
        CHECK_CONTROL,
        "--xcg",
        "0.4",
    ]);
    let text = String::from_utf8(out.stdout).unwrap();
    for want in [
        "-0.8813491",
        "12.62679",
        "342.4439",
        "-266.7707",
        "248.1241",
    ] {
        assert!(text.contains(want), "missing {want} in\n{text}");
    }
}

#[test]
fn trim_json_has_state_control_and_tiny_residual() {
    let out = hil(&[
        "model", "trim", "--vt", "502", "--alt", "0", "--xcg", "0.35", "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["state"].as_array().unwrap().len(), 13);
    assert_eq!(v["control"].as_array().unwrap().len(), 4);
    let residual = v["residual"].as_f64().unwrap();
    assert!(residual < 1e-10, "residual {residual}");
    let throttle = v["control"][0].as_f64().unwrap();
    assert!((throttle - 0.1385).abs() < 1e-4, "throttle {throttle}");
}

#[test]
fn untrimmable_condition_names_the_limit() {
    let out = hil(&["model", "trim", "--vt", "100", "--alt", "0"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("elevator_deg at its limit"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn bad_input_is_one_line_naming_the_argument_with_exit_code_2() {
    let cases: &[(&[&str], &str)] = &[
        (
            &[
                "model",
                "derivs",
                "--state",
                "1,2,3",
                "--control",
                CHECK_CONTROL,
            ],
            "--state",
        ),
        (
            &[
                "model",
                "derivs",
                "--state",
                &CHECK_STATE.replace("0.5", "NaN"),
                "--control",
                CHECK_CONTROL,
            ],
            "--state",
        ),
        (
            &[
                "model",
                "derivs",
                "--state",
                &CHECK_STATE.replacen("500", "0", 1),
                "--control",
                CHECK_CONTROL,
            ],
            "vt_ft_s",
        ),
        (
            &[
                "model",
                "derivs",
                "--state",
                CHECK_STATE,
                "--control",
                "0.9,26,0,0",
            ],
            "elevator_deg",
        ),
        (
            &[
                "model",
                "derivs",
                "--state",
                CHECK_STATE,
                "--control",
                "1.5,0,0,0",
            ],
            "throttle",
        ),
        (
            &[
                "model",
                "derivs",
                "--state",
                CHECK_STATE,
                "--control",
                "0.9,0,0",
            ],
            "--control",
        ),
        (&["model", "trim", "--vt", "-3", "--alt", "0"], "--vt"),
        (&["model", "trim", "--vt", "500", "--alt", "nan"], "--alt"),
        (
            &["model", "trim", "--vt", "500", "--alt", "0", "--xcg", "2"],
            "--xcg",
        ),
    ];
    for (args, needle) in cases {
        let out = hil(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
