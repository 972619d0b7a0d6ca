//! `hil run` through the real process set: lockstep reproduces `hil sim` bit for bit, a
//! real-time run completes with a verdict, a killed child stops the run at once and leaves
//! nothing behind, and two runs at once do not see each other.

use hil_tests::*;
use std::time::{Duration, Instant};

#[test]
fn lockstep_reproduces_the_reference_simulation_bit_for_bit() {
    let _g = pipeline_lock();
    let s = Scratch::new("lockstep");
    for scenario in ["case1", "sensor_noise", "delay_50ms"] {
        let reference = sim_digest(&s, scenario);
        let out = s.join(&format!("run-{scenario}"));
        let o = run_hil(&[
            "run",
            "--scenario",
            scenario,
            "--mode",
            "lockstep",
            "--out",
            &out,
            "--ipc-base",
            &s.ipc_base(),
        ]);
        assert!(
            o.status.success(),
            "{scenario}: {}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        let v = summary(&out);
        assert_eq!(v["mode"], "lockstep");
        assert_eq!(v["status"], "completed");
        assert_eq!(v["frames"], 15000);
        assert_eq!(
            v["trajectory_digest"].as_str().unwrap(),
            reference,
            "{scenario}: process set differs from hil sim"
        );
        assert_eq!(
            v["monitor"]["trajectory_digest"].as_str().unwrap(),
            reference
        );
        assert_eq!(v["monitor"]["frames_dropped"], 0);
        assert_eq!(v["deadline"]["verdict"], "pass");
        for p in ["plant", "sensor", "controller", "actuator"] {
            assert_eq!(v["processes"][p]["exit_code"], 0, "{scenario} {p}");
            assert_eq!(v["processes"][p]["report"]["inbox"]["wrong_run"], 0);
            assert_eq!(v["processes"][p]["report"]["inbox"]["non_finite"], 0);
        }
        assert_clean(&v);
    }
}

#[test]
fn a_three_second_realtime_run_completes_with_a_verdict() {
    let _g = pipeline_lock();
    let s = Scratch::new("realtime");
    let out = s.join("rt");
    let t = Instant::now();
    let o = run_hil(&[
        "run",
        "--scenario",
        "case1",
        "--mode",
        "realtime",
        "--duration",
        "3",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    let wall = t.elapsed();
    let v = summary(&out);
    assert_eq!(v["mode"], "realtime");
    assert_eq!(
        v["status"],
        "completed",
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(v["frames"], 3000);
    assert!(wall >= Duration::from_secs(3), "real time: {wall:?}");
    let misses = v["deadline"]["misses"].as_u64().unwrap();
    let verdict = v["deadline"]["verdict"].as_str().unwrap();
    assert_eq!(
        verdict == "pass",
        misses <= v["deadline"]["budget"].as_u64().unwrap()
    );
    assert_eq!(o.status.success(), verdict == "pass");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.trim_end()
            .lines()
            .last()
            .unwrap()
            .contains(&format!("verdict {}", verdict.to_uppercase())),
        "{text}"
    );
    // Every frame appears once in the turnaround (or is a miss); hops count every frame.
    let lat = &v["latency_ns"];
    assert_eq!(lat["turnaround"]["count"].as_u64().unwrap() + misses, 3000);
    assert_eq!(lat["hop_plant_sensor"]["count"], 3000);
    assert_eq!(lat["wake_late_plant"]["count"], 3000);
    assert_clean(&v);
}

#[test]
fn killing_any_child_stops_the_run_within_a_second_and_leaves_nothing() {
    let _g = pipeline_lock();
    let s = Scratch::new("kill");
    for child in ["plant", "sensor", "controller", "actuator"] {
        let out = s.join(&format!("kill-{child}"));
        let mut h = hil()
            .args([
                "run",
                "--scenario",
                "case1",
                "--mode",
                "realtime",
                "--duration",
                "10",
                "--out",
                &out,
                "--ipc-base",
                &s.ipc_base(),
            ])
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let bin = format!("{child}-proc");
        let pid = wait_for_process(&mut h, &bin, &out);
        std::thread::sleep(Duration::from_millis(800)); // mid-run
        // SAFETY: signalling a child of our hil process by pid.
        unsafe { libc::kill(pid, libc::SIGKILL) };
        let (status, took) = wait_exit(&mut h, Duration::from_secs(3));
        assert!(!status.success(), "{bin}");
        assert!(
            took < Duration::from_secs(1),
            "{bin}: hil took {took:?} to stop"
        );
        let v = summary(&out);
        assert_eq!(v["status"], "aborted");
        let reason = v["reason"].as_str().unwrap();
        assert!(
            reason.contains(&bin) && reason.contains("SIGKILL"),
            "{reason}"
        );
        assert_eq!(v["processes"][child]["signal"], "SIGKILL");
        assert_clean(&v);
        next_run_is_clean(&s, &format!("after-{child}"));
    }
}

#[test]
fn two_runs_at_once_do_not_see_each_others_samples() {
    let _g = pipeline_lock();
    let s = Scratch::new("two");
    let ref1 = sim_digest(&s, "case1");
    let ref2 = sim_digest(&s, "sensor_noise");
    let (o1, o2) = (s.join("a"), s.join("b"));
    let base = s.ipc_base();
    let spawn = |scenario: &str, out: &str| {
        hil()
            .args([
                "run",
                "--scenario",
                scenario,
                "--out",
                out,
                "--ipc-base",
                &base,
            ])
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    let mut a = spawn("case1", &o1);
    let mut b = spawn("sensor_noise", &o2);
    assert!(a.wait().unwrap().success());
    assert!(b.wait().unwrap().success());
    let (va, vb) = (summary(&o1), summary(&o2));
    assert_ne!(va["run_id"], vb["run_id"]);
    assert_eq!(va["trajectory_digest"].as_str().unwrap(), ref1);
    assert_eq!(vb["trajectory_digest"].as_str().unwrap(), ref2);
    for v in [&va, &vb] {
        // Counts add up in lockstep: the frame-rate measurements every frame, the hops
        // into and out of the controller every controller frame.
        let lat = &v["latency_ns"];
        for m in [
            "hop_plant_sensor",
            "hop_actuator_plant",
            "turnaround",
            "compute_plant",
        ] {
            assert_eq!(lat[m]["count"], 15000, "{m}: {lat}");
        }
        for m in [
            "hop_sensor_controller",
            "hop_controller_actuator",
            "compute_controller",
        ] {
            assert_eq!(lat[m]["count"], 1500, "{m}: {lat}");
        }
        for p in ["plant", "sensor", "controller", "actuator"] {
            let inbox = &v["processes"][p]["report"]["inbox"];
            assert_eq!(inbox["wrong_run"], 0);
            // Every frame, plus the FINAL marker downstream of the plant; the actuator gets
            // fresh commands only (lockstep), one per controller frame.
            let expected = match p {
                "plant" => 15000,
                "actuator" => 1501,
                _ => 15001,
            };
            assert_eq!(
                inbox["accepted"].as_u64().unwrap(),
                expected,
                "{p}: {inbox}"
            );
        }
        assert_clean(v);
    }
}

#[test]
fn latency_logs_decode_with_an_independent_reader_and_match_the_summary() {
    let _g = pipeline_lock();
    let s = Scratch::new("hlog");
    let out = s.join("rt");
    let o = run_hil(&[
        "run",
        "--scenario",
        "case1",
        "--mode",
        "realtime",
        "--duration",
        "3",
        "--max-misses",
        "3000",
        "--no-record",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let v = summary(&out);
    assert_eq!(v["latency_logs"].as_array().unwrap().len(), 10);
    let check = std::process::Command::new(python())
        .arg(script("check_latency.py"))
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&check.stdout);
    assert!(
        check.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let c: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(c["measurements"]["hop_plant_sensor"]["count"], 3000);
    assert!(
        c["measurements"]["turnaround"]["intervals"]
            .as_u64()
            .unwrap()
            >= 3
    );
    // Counts add up: every frame once in the turnaround or as a miss; hops every frame.
    let misses = v["deadline"]["misses"].as_u64().unwrap();
    assert_eq!(
        v["latency_ns"]["turnaround"]["count"].as_u64().unwrap() + misses,
        3000
    );
    let causes: u64 = v["deadline"]["causes"]
        .as_object()
        .unwrap()
        .values()
        .map(|x| x.as_u64().unwrap())
        .sum();
    assert_eq!(causes, misses, "every miss explained");
    assert_eq!(v["latency_ns"]["compute_controller"]["count"], 300);
}

#[test]
fn lockstep_with_a_controller_period_longer_than_the_chain_queue_matches_hil_sim() {
    // T = 20 ms: the lockstep actuator runs 19 frames ahead of the plant, more than the
    // chain's queue holds, so its publisher must wait instead of losing positions.
    let _g = pipeline_lock();
    let s = Scratch::new("t20");
    let cfg = s.join("t20.toml");
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/case1.toml"),
    )
    .unwrap();
    std::fs::write(
        &cfg,
        format!("{text}\n[rates]\ncontroller_period_s = 0.02\n"),
    )
    .unwrap();
    let sim = s.join("sim");
    let o = run_hil(&["sim", "--config", &cfg, "--no-record", "--out", &sim]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = s.join("run");
    let o = run_hil(&[
        "run",
        "--config",
        &cfg,
        "--out",
        &run,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let v = summary(&run);
    assert_eq!(v["trajectory_digest"], summary(&sim)["trajectory_digest"]);
    assert_eq!(v["recording"]["dropped"], 0);
    assert_eq!(v["monitor"]["samples_per_topic"]["command"], 751);
    assert_eq!(v["latency_ns"]["hop_controller_actuator"]["count"], 750);
    assert_clean(&v);
}
