//! `hil sim` as a user runs it: files written, schema names kept, errors on bad input.

use hil::summary::{RunMode, SimSummary};

mod common;
use common::{TempDir, hil};

#[test]
fn sim_writes_summary_and_trajectory_with_the_documented_names() {
    let t = TempDir::new("sim");
    let out = t.0.join("case3");
    let o = hil(&[
        "sim",
        "--scenario",
        "case3",
        "--compare-baseline",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Read back as the documented type: every field present under its documented name.
    let v: SimSummary = hil::summary::read(&out.join("summary.json")).unwrap();
    assert_eq!(v.scenario, "case3");
    assert_eq!(v.mode, RunMode::Sim);
    assert_eq!(v.frames, 15000);
    assert!(!v.diverged);
    assert!(v.diverged_at_s.is_none());
    assert_eq!(v.trajectory_digest.len(), 64);
    assert!(v.realtime_factor > 1.0);
    let base = v.baseline.as_ref().expect("baseline");
    let imp = v.improvement.as_ref().expect("improvement");
    let tr_set = &v.flight.tracking;
    for (ch, (nn, bl)) in [
        ("alpha", (tr_set.alpha, base.tracking.alpha)),
        ("beta", (tr_set.beta, base.tracking.beta)),
        ("phi", (tr_set.phi, base.tracking.phi)),
    ] {
        for tr in [nn, bl] {
            assert!(
                tr.rms_pre_deg.is_some() && tr.rms_post_deg.is_some(),
                "{ch}"
            );
            assert!(tr.max_deg.is_finite(), "{ch}");
        }
    }
    for i in [imp.alpha, imp.beta, imp.phi] {
        assert!(i.unwrap() > 0.0);
    }
    let f = &v.flight;
    for s in [f.surfaces.elevator, f.surfaces.aileron, f.surfaces.rudder] {
        assert!(s.max_abs_deg.is_finite() && s.rms_deg.is_finite());
        assert!((0.0..=1.0).contains(&s.saturated_fraction));
    }
    let a = f.ame.expect("the built-in law's AME");
    assert!(
        [
            a.slow.CX, a.slow.CY, a.slow.CZ, a.fast.Cl, a.fast.Cm, a.fast.Cn
        ]
        .iter()
        .all(|v| v.is_finite())
    );
    let n = f.nn.expect("the built-in law's networks");
    assert!(
        [n.w1_norm_max, n.v1_norm_max, n.w2_norm_max, n.v2_norm_max]
            .iter()
            .all(|v| *v > 0.0)
    );
    // The documented JSON names, for readers that are not Rust.
    let raw: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(raw["tracking"]["alpha"]["rms_post_deg"].is_f64());
    assert!(raw["baseline"]["surfaces"]["rudder"]["rms_rate_deg_s"].is_f64());
    assert!(raw["ame"]["fast"]["Cm"].is_f64() && raw["nn"]["v2_norm_max"].is_f64());
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t_s,frame,vt_ft_s,alpha_rad"));
    assert!(
        header.contains("alpha_ref_rad")
            && header.contains("elevator_cmd_deg")
            && header.contains(",rudder_deg,")
            && header.contains(",eps2_r_rad_s,controller_step,measured_vt_ft_s,")
            && header.ends_with(",measured_power_pct")
    );
    assert_eq!(lines.count(), 15000);
    // Every controller step, with its command.
    let steps = std::fs::read_to_string(out.join("controller.csv")).unwrap();
    assert!(steps.starts_with("t_s,frame,throttle_cmd,elevator_cmd_deg,"));
    assert_eq!(steps.lines().count(), 1 + 1500);
    // The resolved config is a valid scenario that reproduces the run.
    let cfg = out.join("config.toml");
    let again = t.0.join("again");
    let o = hil(&[
        "sim",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let w: SimSummary = hil::summary::read(&again.join("summary.json")).unwrap();
    assert_eq!(w.trajectory_digest, v.trajectory_digest);
}

#[test]
fn weights_saved_by_one_run_load_into_another_and_wrong_ones_are_refused() {
    let t = TempDir::new("weights");
    let w = t.0.join("w.json");
    let out = |n: &str| t.0.join(n).display().to_string();
    let o = hil(&[
        "sim",
        "--scenario",
        "case1",
        "--no-record",
        "--save-weights",
        w.to_str().unwrap(),
        "--out",
        &out("learn"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(w.is_file());
    // With the baseline beside it, the networks-on run's weights are saved, not the
    // baseline's zeros: the file is the same.
    let wb = t.0.join("wb.json");
    let o = hil(&[
        "sim",
        "--scenario",
        "case1",
        "--no-record",
        "--compare-baseline",
        "--save-weights",
        wb.to_str().unwrap(),
        "--out",
        &out("learn-b"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(&wb).unwrap(),
        std::fs::read(&w).unwrap(),
        "--compare-baseline saved other weights"
    );
    // Frozen on what case1 learned: the weights are applied and never move.
    let o = hil(&[
        "sim",
        "--scenario",
        "new_manoeuvre",
        "--nn",
        "frozen",
        "--no-record",
        "--load-weights",
        w.to_str().unwrap(),
        "--out",
        &out("frozen"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: SimSummary = hil::summary::read(&t.0.join("frozen/summary.json")).unwrap();
    let nn = v.flight.nn.expect("networks");
    assert_eq!(nn.nn1.w_change_rel, 0.0);
    assert!(nn.enabled);
    // A network of another shape (or scaling) refuses them: bad input, one line.
    let cfg = t.0.join("other.toml");
    let case1 = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/case1.toml"),
    )
    .unwrap();
    for (extra, needle) in [
        (
            "[controller.nn1]\nneurons = 50\n",
            "nn1: shape 10 inputs x 100 neurons",
        ),
        (
            "[controller.input_range]\nangle_rad = 1.0\n",
            "nn1: input scaling",
        ),
    ] {
        std::fs::write(&cfg, format!("{case1}\n{extra}")).unwrap();
        let o = hil(&[
            "sim",
            "--config",
            cfg.to_str().unwrap(),
            "--no-record",
            "--load-weights",
            w.to_str().unwrap(),
            "--out",
            &out("refused"),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("w.json") && err.contains(needle), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
}

#[test]
fn sim_rejects_bad_input_with_exit_code_2() {
    let t = TempDir::new("simbad");
    let bad = t.0.join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\nduration_s = 1.0\n[flight]\nvt_ft_s = 600.0\naltitude_ft = 0.0\n[manoeuvre]\n[controller]\nk2 = [0.8, 1.5, 0.8]\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--scenario".into(), "nope".into()],
            "[possible values: case1, case2",
        ),
        (
            vec!["--config".into(), bad.display().to_string()],
            "controller.k2[1]",
        ),
        (
            vec![
                "--config".into(),
                t.0.join("missing.toml").display().to_string(),
            ],
            "cannot read",
        ),
        (
            vec![
                "--scenario".into(),
                "case1".into(),
                "--config".into(),
                bad.display().to_string(),
            ],
            "cannot be used with",
        ),
        (vec!["--out".into(), "/proc/forbidden/dir".into()], "--out"),
    ];
    for (args, needle) in cases {
        let mut full = vec!["sim".to_string()];
        full.extend(args.clone());
        let refs: Vec<&str> = full.iter().map(String::as_str).collect();
        let o = hil(&refs);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"));
    }
}

/// `hil margins`: a JSON object per loop with the documented fields; a scenario whose
/// unperturbed run departs exits 1 and says why; a bad scenario is bad input.
#[test]
fn margins_name_every_loop_and_refuse_a_departing_run() {
    let o = hil(&["margins", "--scenario", "case1", "--nn", "off", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for lp in ["elevator", "aileron", "rudder", "all"] {
        let l = &v["loops"][lp];
        for f in [
            "gain_margin_up_db",
            "gain_margin_down_db",
            "delay_margin_ms",
        ] {
            assert!(l[f].is_f64(), "{lp}.{f}: {l}");
        }
        assert!(l["delay_margin_ms"].as_f64().unwrap() > 0.0, "{lp}: {l}");
    }
    // The scan's steps are in the result: the default 2 dB and 10 ms.
    assert_eq!(v["scan"]["gain_step_db"], 2.0, "{v}");
    assert_eq!(v["scan"]["delay_step_ms"], 10.0, "{v}");
    for (flag, value, range) in [
        ("--scan-db", "0.1", "allowed range [0.25, 20] dB"),
        ("--scan-ms", "500", "allowed range [1, 200] ms"),
    ] {
        let o = hil(&["margins", flag, value]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {err}");
        assert!(err.contains(&format!("{flag} {value}: {range}")), "{err}");
    }
    // The seed's law on the seed's actuators limit-cycles (case1_act40's own, INDI, does not).
    let o = hil(&[
        "margins",
        "--scenario",
        "case1_act40",
        "--set",
        "controller.law=\"shin_kim\"",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(
        out.contains("unperturbed run departs (limit cycle"),
        "{out}"
    );
    let o = hil(&["margins", "--scenario", "nope"]);
    assert_eq!(o.status.code(), Some(2));
}

/// `hil run --help` and `hil sim --help` name every built-in scenario, from the scenario
/// crate's own list (a hand-kept list in the help named 10 of 14 once).
#[test]
fn the_help_lists_every_built_in_scenario() {
    for cmd in ["run", "sim"] {
        let o = hil(&[cmd, "--help"]);
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success());
        for (name, _) in scenario::BUILTIN {
            assert!(
                text.contains(&format!(" {name},")) || text.contains(&format!(" {name}]")),
                "{cmd}: {name} missing"
            );
        }
    }
}
