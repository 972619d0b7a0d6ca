//! `hil sim` as a user runs it: files written, schema names kept, errors on bad input.

use std::path::PathBuf;
use std::process::Command;

struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("hil-test-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn hil(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hil"))
        .args(args)
        .output()
        .unwrap()
}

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
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["scenario"], "case3");
    assert_eq!(v["mode"], "sim");
    assert_eq!(v["frames"], 15000);
    assert_eq!(v["diverged"], false);
    assert!(v["diverged_at_s"].is_null());
    assert_eq!(v["trajectory_digest"].as_str().unwrap().len(), 64);
    assert!(v["realtime_factor"].as_f64().unwrap() > 1.0);
    for ch in ["alpha", "beta", "phi"] {
        for k in ["rms_pre_deg", "rms_post_deg", "max_deg"] {
            assert!(v["tracking"][ch][k].is_f64(), "tracking.{ch}.{k}");
            assert!(
                v["baseline"]["tracking"][ch][k].is_f64(),
                "baseline.tracking.{ch}.{k}"
            );
        }
        assert!(v["improvement"][ch].as_f64().unwrap() > 0.0);
    }
    for s in ["elevator", "aileron", "rudder"] {
        for k in ["max_abs_deg", "rms_deg", "saturated_fraction"] {
            assert!(v["surfaces"][s][k].is_f64(), "surfaces.{s}.{k}");
        }
    }
    for k in ["CX", "CY", "CZ"] {
        assert!(v["ame"]["slow"][k].is_f64());
    }
    for k in ["Cl", "Cm", "Cn"] {
        assert!(v["ame"]["fast"][k].is_f64());
    }
    for k in ["w1_norm_max", "v1_norm_max", "w2_norm_max", "v2_norm_max"] {
        assert!(v["nn"][k].as_f64().unwrap() > 0.0);
    }
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t_s,frame,vt_ft_s,alpha_rad"));
    assert!(
        header.contains("alpha_ref_rad")
            && header.contains("elevator_cmd_deg")
            && header.ends_with("rudder_deg")
    );
    assert_eq!(lines.count(), 15000);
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
    let w: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(again.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(w["trajectory_digest"], v["trajectory_digest"]);
}

#[test]
fn sim_rejects_bad_input_with_exit_code_2() {
    let t = TempDir::new("simbad");
    let bad = t.0.join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\nduration_s = 1.0\n[flight]\nvt_ft_s = 600.0\naltitude_ft = 0.0\n[manoeuvre]\n[controller]\nk2 = [0.8, 1.5, 0.8]\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--scenario".into(), "nope".into()], "known: case1"),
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
