//! FMI: the F-16 exported as a co-simulation FMU (`hil fmu export`), checked by a tool not
//! written here (fmpy, installed by scripts/test.sh): its model description validates, and
//! fed the commands of a `hil sim` run it flies that run's trajectory.

use hil_tests::*;
use std::process::Command;

fn check_fmu(args: &[&str]) -> (bool, serde_json::Value) {
    let o = Command::new(python())
        .arg(script("check_fmu.py"))
        .args(args)
        .output()
        .expect("run check_fmu.py");
    let text = String::from_utf8_lossy(&o.stdout);
    // fmpy's logger prints the FMU's messages before the JSON.
    let json = &text[text.find('{').unwrap_or_else(|| panic!("no JSON: {text}"))..];
    let v: serde_json::Value = serde_json::from_str(json.trim())
        .unwrap_or_else(|e| panic!("{e}: {text}{}", String::from_utf8_lossy(&o.stderr)));
    (o.status.success(), v)
}

fn export(s: &Scratch, args: &[&str]) -> String {
    let out = s.join("F16.fmu");
    let mut all = vec!["fmu", "export", "--out", &out];
    all.extend_from_slice(args);
    let o = run_hil(&all);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

#[test]
fn the_exported_fmu_validates_and_flies_hil_sims_trajectory_in_fmpy() {
    let s = Scratch::new("fmu-parity");
    let fmu = export(&s, &["--scenario", "case1"]);
    let run = sim_in(&s, "sim", &["--scenario", "case1", "--no-record"]);
    let (ok, v) = check_fmu(&[&fmu, &run]);
    assert!(ok, "{v:#}");
    assert_eq!(
        v["problems"],
        serde_json::json!([]),
        "fmpy.validate_fmu: {v:#}"
    );
    assert_eq!(v["frames"], 15000, "{v:#}");
    assert_eq!(v["compared"], 15000 * 13, "{v:#}");
    assert!(v["max_rel"].as_f64().unwrap() <= 1e-9, "{v:#}");

    // Its parameters are the scenario's: the FMU with the elevator damage and xcg set
    // through fmpy is hil sim with the same --set; without them it is not.
    let sets = ["flight.xcg=0.3", "damage[0].elevator=0.3"];
    let mut args = vec!["--scenario", "case1", "--no-record"];
    for x in &sets {
        args.extend_from_slice(&["--set", x]);
    }
    let edited = sim_in(&s, "sim-edited", &args);
    let mut check = vec![fmu.as_str(), edited.as_str()];
    for x in &sets {
        check.extend_from_slice(&["--set", x]);
    }
    let (ok, v) = check_fmu(&check);
    assert!(ok && v["max_rel"].as_f64().unwrap() <= 1e-9, "{v:#}");
    let (ok, v) = check_fmu(&[&fmu, &edited]);
    assert!(
        !ok,
        "the FMU without the parameters flew the edited run: {v:#}"
    );
}

#[test]
fn the_fmu_refuses_bad_parameters_and_steps_with_a_logged_error() {
    let s = Scratch::new("fmu-refusals");
    let fmu = export(&s, &["--scenario", "case1"]);
    let (ok, v) = check_fmu(&[&fmu, "--refusals"]);
    assert!(ok, "{v:#}");
    let logged: Vec<String> = v["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["logged"].to_string())
        .collect();
    assert!(
        logged[0].contains("flight.xcg") && logged[0].contains("[0, 1]"),
        "{logged:?}"
    );
}

#[test]
fn fmu_export_of_a_bad_scenario_or_path_fails_naming_it() {
    let s = Scratch::new("fmu-bad");
    let o = run_hil(&[
        "fmu",
        "export",
        "--scenario",
        "case1",
        "--set",
        "flight.xcg=2",
        "--out",
        &s.join("x.fmu"),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("flight.xcg") && err.contains("[0, 1]"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let o = run_hil(&[
        "fmu",
        "export",
        "--scenario",
        "case1",
        "--out",
        &s.join("no/such/dir/x.fmu"),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_ne!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("no/such/dir/x.fmu"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
