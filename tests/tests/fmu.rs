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

// ---- Import: a controller FMU in the controller's place -------------------------------

/// libpython of the test venv: pythonfmu's binaries expect their host to provide
/// Python's symbols (they assume a Python process), so the host preloads it.
fn libpython() -> String {
    let o = Command::new(python())
        .args([
            "-c",
            "import os, sysconfig; print(os.path.join(sysconfig.get_config_var('LIBDIR'), sysconfig.get_config_var('LDLIBRARY')))",
        ])
        .output()
        .expect("python");
    String::from_utf8_lossy(&o.stdout).trim().to_string()
}

/// Build a controller FMU with pythonfmu (a third-party exporter) from `script` (relative
/// to the repository) into `s`; its path.
fn pythonfmu(s: &Scratch, script: &str, model: &str) -> String {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(script);
    let o = Command::new(python())
        .args(["-m", "pythonfmu", "build", "-f"])
        .arg(&src)
        .args(["--dest", &s.join("")])
        .output()
        .expect("pythonfmu");
    assert!(
        o.status.success(),
        "pythonfmu build {script}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let fmu = s.join(&format!("{model}.fmu"));
    assert!(std::path::Path::new(&fmu).is_file(), "{fmu}");
    fmu
}

#[test]
fn a_third_party_controller_fmu_flies_case1_in_lockstep_with_its_own_digest_run_to_run() {
    let _g = pipeline_lock();
    let s = Scratch::new("fmu-pd");
    let fmu = pythonfmu(&s, "examples/fmu/pd_controller.py", "PdController");
    let ctl = format!("fmu:{fmu}");
    let lib = libpython();
    let fly = |tag: &str| {
        sim_in(
            &s,
            tag,
            &["--controller", &ctl, "--fmu-preload", &lib, "--no-record"],
        )
    };
    let (a, b) = (sim_summary(&fly("sim-a")), sim_summary(&fly("sim-b")));
    assert!(!a.diverged, "{:?}", a.diverged_reason);
    assert_eq!(a.trajectory_digest, b.trajectory_digest);
    assert_ne!(
        a.trajectory_digest,
        sim_summary(&sim_in(&s, "builtin", &["--no-record"])).trajectory_digest,
        "the FMU flew the built-in law"
    );
    // The same FMU with its entries deflated, as most exporters write them: the same flight.
    let deflated = s.join("PdDeflated.fmu");
    let o = Command::new(python())
        .args([
            "-c",
            "import sys, zipfile\nsrc = zipfile.ZipFile(sys.argv[1])\nwith zipfile.ZipFile(sys.argv[2], 'w', zipfile.ZIP_DEFLATED) as d:\n    [d.writestr(i.filename, src.read(i.filename)) for i in src.infolist()]",
            &fmu,
            &deflated,
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = sim_summary(&sim_in(
        &s,
        "sim-deflated",
        &[
            "--controller",
            &format!("fmu:{deflated}"),
            "--fmu-preload",
            &lib,
            "--no-record",
        ],
    ));
    assert_eq!(d.trajectory_digest, a.trajectory_digest);
    assert!(a.flight.nn.is_none() && a.flight.ame.is_none());
    assert_eq!(a.flight.controller.name.as_deref(), Some("PdController"));
    // It tracks: alpha within 1.5 deg rms after the damage (the PD's own figure, 1.16).
    assert!(a.flight.tracking.alpha.rms_post_deg.unwrap() < 1.5);

    // The process set hosts the same FMU in controller-proc: the same flight, bit for bit.
    // Its own TMPDIR: the FMU is unpacked there (by hil's check and by controller-proc)
    // and must be gone after, with what a host killed by SIGKILL left there before (a pid
    // above the kernel's pid_max: never a live process).
    let out = s.join("lockstep");
    let tmp = s.join("tmp");
    std::fs::create_dir_all(std::path::Path::new(&tmp).join("hil-fmu-4294967294-0/binaries"))
        .unwrap();
    let o = hil()
        .args([
            "run",
            "--controller",
            &ctl,
            "--fmu-preload",
            &lib,
            "--no-record",
            "--out",
            &out,
        ])
        .args(["--ipc-base", &s.ipc_base()])
        .env("TMPDIR", &tmp)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", why_failed(&out));
    let run = summary(&out);
    assert_eq!(run.trajectory_digest, a.trajectory_digest);
    assert_eq!(latency_count(&run, "compute_controller"), 1500);
    assert_eq!(run.flight.controller.name.as_deref(), Some("PdController"));
    assert_clean(&run);
    let left: Vec<_> = std::fs::read_dir(&tmp)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .collect();
    assert!(left.is_empty(), "unpacked FMUs left behind: {left:?}");
}

#[test]
fn a_controller_fmu_in_real_time_has_its_compute_time_measured_and_accounted() {
    let _g = pipeline_lock();
    let s = Scratch::new("fmu-rt");
    let fmu = pythonfmu(&s, "examples/fmu/pd_controller.py", "PdController");
    let ctl = format!("fmu:{fmu}");
    let lib = libpython();
    let out = s.join("rt");
    // A miss budget: the machine's timing must not decide the test (README, Tests).
    let o = run_hil(&[
        "run",
        "--mode",
        "realtime",
        "--duration",
        "2",
        "--max-misses",
        "200",
        "--controller",
        &ctl,
        "--fmu-preload",
        &lib,
        "--no-record",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    let run = summary(&out);
    assert!(o.status.success(), "{}", why_failed(&out));
    assert_misses_explained(&run);
    assert_accounted(&run, &[("compute_controller", 200)]);
    assert!(latency_count(&run, "compute_controller") > 0);
    assert!(run.latency_ns["compute_controller"].p99 > 0);
    assert_clean(&run);
}

#[test]
fn a_controller_fmu_that_fails_a_call_ends_the_run_naming_the_call_and_its_status() {
    let _g = pipeline_lock();
    let s = Scratch::new("fmu-fail");
    let fmu = pythonfmu(&s, "tests/fmu/failing_controller.py", "FailingController");
    let ctl = format!("fmu:{fmu}");
    let lib = libpython();
    let out = s.join("run");
    let o = run_hil(&[
        "run",
        "--controller",
        &ctl,
        "--fmu-preload",
        &lib,
        "--no-record",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(!o.status.success());
    let run = summary(&out);
    let reason = run.reason.clone().unwrap_or_default();
    assert!(
        reason.contains("fmi2DoStep returned fmi2Discard") && reason.contains("frame 1000"),
        "{}",
        why_failed(&out)
    );
    assert_clean(&run);
    // hil sim: the run ends there, what was flown kept.
    let out = s.join("sim");
    let o = run_hil(&[
        "sim",
        "--controller",
        &ctl,
        "--fmu-preload",
        &lib,
        "--no-record",
        "--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(1));
    let v = sim_summary(&out);
    assert!(v.diverged_reason.unwrap_or_default().contains("fmi2DoStep"));
    let rows = std::fs::read_to_string(format!("{out}/trajectory.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 1 + 1000);
}

#[test]
fn a_controller_fmu_with_other_names_flies_through_a_mapping_file_and_is_refused_without() {
    let s = Scratch::new("fmu-map");
    let fmu = pythonfmu(&s, "tests/fmu/renamed_controller.py", "RenamedController");
    let ctl = format!("fmu:{fmu}");
    let lib = libpython();
    let map = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fmu/renamed.toml");
    let map = map.to_str().unwrap();
    let out = sim_in(
        &s,
        "mapped",
        &[
            "--controller",
            &ctl,
            "--fmu-preload",
            &lib,
            "--fmu-mapping",
            map,
            "--set",
            "duration_s=2",
            "--no-record",
        ],
    );
    // It holds the trim it was given through the renamed parameters.
    let trim = scenario::builtin("case1").unwrap().trim().unwrap().control;
    let csv = std::fs::read_to_string(format!("{out}/trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let col = lines
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == "elevator_cmd_deg")
        .unwrap();
    let mut rows = 0;
    for l in lines {
        let v: f64 = l.split(',').nth(col).unwrap().parse().unwrap();
        assert_eq!(v, trim.elevator_deg);
        rows += 1;
    }
    assert_eq!(rows, 2000);

    // Refused before anything starts, exit 2, naming what is wrong.
    let refused = |args: &[&str], needles: &[&str]| {
        let o = run_hil(args);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
    };
    let o = s.join("x");
    refused(
        &[
            "sim",
            "--controller",
            &ctl,
            "--fmu-preload",
            &lib,
            "--out",
            &o,
        ],
        &["input AoA is not one the host feeds", "--fmu-mapping"],
    );
    let bad_map = s.join("bad.toml");
    std::fs::write(&bad_map, "[names]\nalpha = \"AoA\"\n").unwrap();
    refused(
        &[
            "run",
            "--controller",
            &ctl,
            "--fmu-preload",
            &lib,
            "--fmu-mapping",
            &bad_map,
            "--out",
            &o,
        ],
        &["bad.toml", "names.alpha", "alpha_rad"],
    );
    // The F-16 FMU of `hil fmu export` is a plant, not a controller.
    let plant = export(&s, &["--scenario", "case1"]);
    refused(
        &["sim", "--controller", &format!("fmu:{plant}"), "--out", &o],
        &["is not one the host feeds"],
    );
    refused(
        &["sim", "--controller", &format!("fmu:{map}"), "--out", &o],
        &["not an FMU"],
    );
    refused(
        &["sim", "--controller", "fmu:/no/such.fmu", "--out", &o],
        &["controller.fmu.path", "/no/such.fmu"],
    );
}
