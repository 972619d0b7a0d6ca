//! `hil replay` and `hil diff` as a controller developer uses them after a change: a run
//! replays to the same commands bit for bit, a changed controller is caught at its first
//! frame, and bad input is refused with exit code 2.

use std::path::Path;
use std::process::Output;

mod common;
use common::{TempDir, hil};

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `hil sim` of `scenario` for `seconds`, with `extra` overrides, into `dir`.
fn sim(dir: &Path, scenario: &str, seconds: &str, extra: &[&str]) {
    let duration = format!("duration_s={seconds}");
    let mut args = vec![
        "sim",
        "--scenario",
        scenario,
        "--no-record",
        "--set",
        &duration,
        "--out",
        dir.to_str().unwrap(),
    ];
    for e in extra {
        args.extend(["--set", e]);
    }
    let o = hil(&args);
    assert!(o.status.success(), "{}", text(&o));
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(o)))
}

#[test]
fn a_run_replays_to_its_own_commands_and_a_changed_gain_is_caught_at_its_first_frame() {
    let t = TempDir::new("replay-open");
    let run = t.0.join("run");
    // Damage at 5 s, the aware law's delay line: the networks and every filter in play.
    sim(&run, "delay_50ms_f16_act_comp", "6", &[]);
    let out = t.0.join("out");
    let o = hil(&[
        "replay",
        run.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let j = json(&o);
    assert_eq!(j["identical"], true, "{j}");
    assert_eq!(j["steps"], 600, "{j}");
    for s in j["signals"].as_array().unwrap() {
        assert_eq!(s["compared"], 600, "{s}");
        assert_eq!(s["max_abs"], 0.0, "{s}");
    }
    // replay.json is the same document.
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("replay.json")).unwrap()).unwrap();
    assert_eq!(file["signals"], j["signals"]);

    // The change under test: the seed law's K1 of alpha 0.9 -> 0.91 (the aware law above
    // has bandwidths instead).
    let seed = t.0.join("seed");
    sim(&seed, "case1", "6", &[]);
    let o = hil(&[
        "replay",
        seed.to_str().unwrap(),
        "--set",
        "controller.k1=[0.91,0.9,0.9]",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let printed = text(&o);
    // The first controller step (frame 0) still meets the trim; the second does not.
    assert!(
        printed.contains("result: DIFFERS from frame 10 (t 0.010 s), elevator_cmd_deg"),
        "{printed}"
    );
    // A tolerance wide enough for the change passes it, and says so.
    let o = hil(&[
        "replay",
        seed.to_str().unwrap(),
        "--set",
        "controller.k1=[0.91,0.9,0.9]",
        "--tol",
        "*=30",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("result: within tolerance"),
        "{}",
        text(&o)
    );
}

#[test]
fn two_runs_are_compared_signal_by_signal_with_their_first_divergence() {
    let t = TempDir::new("replay-closed");
    let (a, b, c) = (t.0.join("a"), t.0.join("b"), t.0.join("c"));
    sim(&a, "case1", "3", &[]);
    sim(&b, "case1", "3", &[]);
    sim(&c, "case1", "3", &["controller.k1=[0.91,0.9,0.9]"]);
    let (sa, sb, sc) = (
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        c.to_str().unwrap(),
    );
    let o = hil(&["diff", sa, sb, "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let j = json(&o);
    assert_eq!(j["same_digest"], true);
    assert!(j["first_divergence"].is_null(), "{j}");
    assert_eq!(j["plot"], format!("hil plot {sa} --compare {sb}"));
    assert!(j["signals"].as_array().unwrap().len() >= 40, "{j}");

    let o = hil(&["diff", sa, sc, "--json"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let j = json(&o);
    assert_eq!(j["same_digest"], false);
    // The command changes at the second controller step (frame 10), the states after it.
    assert_eq!(
        j["first_divergence"]["frame"], 10,
        "{}",
        j["first_divergence"]
    );
    assert_eq!(j["first_divergence"]["signal"], "elevator_cmd_deg");
    let alpha = j["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["metric"] == "tracking.alpha.rms_pre_deg")
        .unwrap();
    assert_ne!(alpha["delta"], 0.0, "{alpha}");

    // A shorter run differs even where every frame it has agrees.
    let short = t.0.join("short");
    sim(&short, "case1", "2", &[]);
    let o = hil(&["diff", sa, short.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("result: DIFFERS: A has 3000 frames, B 2000"),
        "{}",
        text(&o)
    );
}

#[test]
fn bad_input_is_refused_naming_the_file_or_argument() {
    let t = TempDir::new("replay-bad");
    let run = t.0.join("run");
    sim(&run, "case1", "1", &[]);
    let r = run.to_str().unwrap();
    let refused = |args: &[&str], expect: &str| {
        let o = hil(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        let msg = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(msg.contains(expect), "{args:?}: {msg}");
        assert!(!msg.contains("panicked"), "{msg}");
    };
    let nowhere = t.0.join("nowhere");
    refused(
        &["replay", nowhere.to_str().unwrap()],
        "config.toml: no such file",
    );
    refused(
        &["replay", r, "--tol", "pitch=1"],
        "--tol pitch=1: no signal `pitch`; the signals are: throttle_cmd, elevator_cmd_deg",
    );
    refused(
        &["replay", r, "--set", "controller.k1=[2,0.9,0.9]"],
        "controller.k1",
    );
    // A file cut short names its line.
    let traj = run.join("trajectory.csv");
    let full = std::fs::read_to_string(&traj).unwrap();
    std::fs::write(&traj, &full[..full.len() - 10]).unwrap();
    refused(&["replay", r], "trajectory.csv: line 1001: the last row");
    // An older run's file, without the columns a replay needs.
    let header_end = full.find(",controller_step").unwrap();
    let old: String = full
        .lines()
        .map(|l| {
            let keep = l.split(',').count() - 14;
            l.split(',').take(keep).collect::<Vec<_>>().join(",") + "\n"
        })
        .collect();
    assert!(old.starts_with(&full[..header_end]));
    std::fs::write(&traj, old).unwrap();
    refused(
        &["replay", r],
        "no column `controller_step` in the header (a run recorded by an older hil: run it again)",
    );
    std::fs::remove_file(run.join("controller.csv")).unwrap();
    refused(
        &["replay", r],
        "controller.csv: No such file or directory (os error 2) (a run recorded by an older hil: run it again)",
    );
    refused(&["diff", r, nowhere.to_str().unwrap()], "summary.json");
}
