//! `hil run` through the real process set: lockstep reproduces `hil sim` bit for bit, a
//! real-time run completes with a verdict, a killed child stops the run at once and leaves
//! nothing behind, and two runs at once do not see each other.

use hil_tests::*;
use std::time::{Duration, Instant};

#[test]
fn lockstep_reproduces_the_reference_simulation_bit_for_bit() {
    let _g = pipeline_lock();
    let s = Scratch::new("lockstep");
    // Every waiting strategy must give the same run: the default (futex wake-ups, once per
    // batch, the chain on one core), the chain unpinned, iceoryx2 events, a wake-up per
    // sample, the adaptive spin and polling; and every kind of actuator.
    let variants: [(&str, &str); 9] = [
        ("case1", ""),
        ("case1", "pipeline.lockstep.share_core=false"),
        ("case1", "pipeline.wait=\"event\""),
        ("case1", "pipeline.batch_wakeups=false"),
        ("case1", "pipeline.wait=\"spin\""),
        ("case1", "pipeline.wait=\"poll\""),
        ("sensor_noise", ""),
        ("delay_50ms", ""),
        // The F-16's first-order, rate-limited actuators, in the actuator process and in
        // INDI's copy of them (which receives the commands the delay later).
        ("delay_50ms_f16_act_comp", ""),
    ];
    let ipc_base = s.ipc_base();
    for (i, (scenario, set)) in variants.into_iter().enumerate() {
        let reference = sim_digest(&s, scenario);
        let out = s.join(&format!("run-{scenario}-{i}"));
        let mut args = vec![
            "run",
            "--scenario",
            scenario,
            "--mode",
            "lockstep",
            "--out",
            &out,
            "--ipc-base",
            &ipc_base,
        ];
        if !set.is_empty() {
            args.extend(["--set", set]);
        }
        let o = run_hil(&args);
        assert!(
            o.status.success(),
            "{scenario} {set}: {}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        let v = summary(&out);
        assert_eq!(v.mode, RunMode::Lockstep);
        assert_eq!(v.status, Status::Completed);
        assert_eq!(v.frames, 15000);
        assert_eq!(
            v.trajectory_digest, reference,
            "{scenario} {set}: process set differs from hil sim"
        );
        assert_eq!(v.monitor.trajectory_digest, reference);
        assert_eq!(v.monitor.frames_dropped, 0);
        assert_eq!(v.deadline.verdict, Verdict::Pass);
        // The chain shares a core unless told not to, or spinning (which needs cores of
        // its own); the processes say where the OS had them.
        let shared = !set.contains("share_core=false") && !set.contains("spin");
        assert_eq!(v.chain_core.is_some(), shared, "{scenario} {set}");
        for p in Process::CHAIN {
            let exit = v.processes[&p].exit.as_ref().expect("exit");
            assert_eq!(exit.exit_code, Some(0), "{scenario} {set} {p}");
            assert_eq!(report(&v, p).inbox.wrong_run, 0);
            assert_eq!(report(&v, p).inbox.non_finite, 0);
            let placement = &report(&v, p).placement;
            // Idle states are real time's business: lockstep keeps its core busy.
            assert_eq!(placement.cpu_dma_latency_us, None, "{scenario} {set} {p}");
            match v.chain_core {
                Some(c) => {
                    assert_eq!(placement.cores, vec![c], "{scenario} {set} {p}");
                    assert_eq!(placement.policy, "batch", "{scenario} {set} {p}");
                }
                None => {
                    assert_eq!(
                        placement.cores,
                        runtime::sched::allowed_cores(),
                        "{scenario} {set} {p}"
                    );
                    assert_eq!(placement.policy, "other", "{scenario} {set} {p}");
                }
            }
        }
        assert_clean(&v);
    }
}

#[test]
fn a_lockstep_chain_takes_a_core_no_other_run_holds() {
    let _g = pipeline_lock();
    let s = Scratch::new("core-claim");
    let cores = runtime::sched::allowed_cores();
    // Hold a core as another run would (the launcher's claim, an abstract socket name):
    // the first one free, normally the first core.
    let held = runtime::sched::CoreClaim::take(&cores).expect("a free core");
    let held_core = held.core();
    let v = short_lockstep_run(&s, "run");
    // Another free core if there is one (the next one when no other run is about); else
    // the chain runs unpinned.
    assert_ne!(v.chain_core, Some(held_core), "cores {cores:?}");
    if cores.len() > 1 && held_core == cores[0] {
        assert_eq!(v.chain_core, Some(cores[1]), "cores {cores:?}");
    }
    for p in Process::CHAIN {
        let placement = &report(&v, p).placement;
        match v.chain_core {
            Some(c) => assert_eq!(placement.cores, vec![c], "{p}"),
            None => assert_eq!(placement.cores, cores, "{p}"),
        }
    }
    // With every core held, the chain runs unpinned and the run says why.
    let rest: Vec<_> = std::iter::from_fn(|| runtime::sched::CoreClaim::take(&cores)).collect();
    let v = short_lockstep_run(&s, "all-held");
    drop(rest);
    assert_eq!(v.chain_core, None, "cores {cores:?}");
    assert!(
        v.warnings
            .iter()
            .any(|w| w.contains("other runs on this machine hold every core")),
        "{:?}",
        v.warnings
    );
    drop(held);
    // Released, the core is the next run's.
    let v = short_lockstep_run(&s, "run2");
    assert_eq!(v.chain_core, Some(held_core));
    assert_clean(&v);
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
    assert_eq!(v.mode, RunMode::Realtime);
    assert_eq!(
        v.status,
        Status::Completed,
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(v.frames, 3000);
    assert!(wall >= Duration::from_secs(3), "real time: {wall:?}");
    let misses = v.deadline.misses;
    let pass = v.deadline.verdict == Verdict::Pass;
    assert_eq!(pass, misses <= v.deadline.budget);
    assert_eq!(o.status.success(), pass);
    assert_misses_explained(&v);
    let verdict = if pass { "pass" } else { "fail" };
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.trim_end()
            .lines()
            .last()
            .unwrap()
            .contains(&format!("verdict {}", verdict.to_uppercase())),
        "{text}"
    );
    // Every frame appears once in the turnaround or is a miss; every other measurement
    // adds up likewise (a frame a stage skipped under load is counted as skipped).
    assert_eq!(latency_count(&v, "turnaround") + misses, 3000);
    assert_rt_accounted(&v, 3000);
    // cpu_idle = "poll" (the default): spinners on the chain's core (all four on core 0)
    // exactly where the kernel has no cpuidle driver to read the latency request.
    let spun: &[usize] = if runtime::sched::idle_request_acts_here() {
        &[]
    } else {
        &[0]
    };
    assert_eq!(v.idle_spinners, spun);
    // rehearse_controller (the default): a rehearsal before every controller frame but the
    // first and one after the last (300), but for frames the controller never saw.
    let c = report(&v, Process::Controller);
    let runtime::report::StageReport::Controller(counts) = c.extra else {
        panic!("the controller's report: {:?}", c.extra)
    };
    assert!(
        counts.rehearsals <= 300 && counts.rehearsals + c.inbox.skipped >= 300,
        "{counts:?}, {:?}",
        c.inbox
    );
    assert!(!counts.rehearsal_lost || c.inbox.skipped >= 8, "{counts:?}");
    // cpu_idle = "poll" (the default): every stage holds the cores out of idle states, or
    // its warnings say why it could not (the device is root's).
    let allowed = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .is_ok();
    for p in Process::CHAIN {
        let r = report(&v, p);
        if allowed {
            assert_eq!(r.placement.cpu_dma_latency_us, Some(0), "{p}");
        } else {
            assert_eq!(r.placement.cpu_dma_latency_us, None, "{p}");
            assert!(
                r.warnings
                    .iter()
                    .any(|w| w.contains("/dev/cpu_dma_latency")),
                "{p}: {:?}",
                r.warnings
            );
        }
    }
    assert_clean(&v);
}

/// A real-time run of `frames` with the built-in controller: every measurement adds up, the
/// per-frame ones to `frames`, the controller's compute to its controller frames; a frame a
/// stage skipped (a stall of the machine) is a frame the plant missed.
fn assert_rt_accounted(v: &RunSummary, frames: u64) {
    let every = [
        "turnaround",
        "hop_actuator_plant",
        "compute_plant",
        "wake_late_plant",
        "hop_plant_sensor",
        "compute_sensor",
        "hop_sensor_controller",
        "hop_controller_actuator",
        "compute_actuator",
    ];
    let mut expected: Vec<(&str, u64)> = every.iter().map(|m| (*m, frames)).collect();
    expected.push(("compute_controller", frames / 10));
    assert_accounted(v, &expected);
    let skipped = report(v, Process::Sensor).inbox.skipped;
    assert!(
        skipped <= v.deadline.misses,
        "a skipped frame is a missed frame"
    );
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
        assert_eq!(v.status, Status::Aborted);
        let reason = v.reason.as_deref().unwrap();
        assert!(
            reason.contains(&bin) && reason.contains("SIGKILL"),
            "{reason}"
        );
        let p = v
            .processes
            .iter()
            .find(|(p, _)| p.name() == child)
            .map(|(_, i)| i.exit.clone().expect("exit"))
            .unwrap();
        assert_eq!(p.signal.as_deref(), Some("SIGKILL"));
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
    assert_ne!(va.run_id, vb.run_id);
    assert_eq!(va.trajectory_digest, ref1);
    assert_eq!(vb.trajectory_digest, ref2);
    for v in [&va, &vb] {
        // Counts add up in lockstep: the frame-rate measurements every frame, the hops
        // into and out of the controller every controller frame.
        for m in [
            "hop_plant_sensor",
            "hop_actuator_plant",
            "turnaround",
            "compute_plant",
        ] {
            assert_eq!(latency_count(v, m), 15000, "{m}: {:?}", v.latency_ns);
        }
        for m in [
            "hop_sensor_controller",
            "hop_controller_actuator",
            "compute_controller",
        ] {
            assert_eq!(latency_count(v, m), 1500, "{m}: {:?}", v.latency_ns);
        }
        for p in Process::CHAIN {
            let inbox = report(v, p).inbox;
            assert_eq!(inbox.wrong_run, 0);
            // Every frame, plus the FINAL marker downstream of the plant; the actuator gets
            // fresh commands only (lockstep), one per controller frame.
            let expected = match p {
                Process::Plant => 15000,
                Process::Actuator => 1501,
                _ => 15001,
            };
            assert_eq!(inbox.accepted, expected, "{p}: {inbox:?}");
        }
        assert_accounted(v, &[("turnaround", 15000), ("compute_controller", 1500)]);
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
    assert_eq!(v.latency_logs.len(), 10);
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
    // The independent reader counts what the summary counts.
    assert_eq!(
        c["measurements"]["hop_plant_sensor"]["count"],
        latency_count(&v, "hop_plant_sensor")
    );
    assert_rt_accounted(&v, 3000);
    assert!(
        c["measurements"]["turnaround"]["intervals"]
            .as_u64()
            .unwrap()
            >= 3
    );
    // Counts add up: every frame once in the turnaround or as a miss; hops every frame.
    let misses = v.deadline.misses;
    assert_eq!(latency_count(&v, "turnaround") + misses, 3000);
    assert_misses_explained(&v);
}

#[test]
fn lockstep_with_long_controller_periods_matches_hil_sim() {
    // T = 20 ms: the lockstep actuator runs 19 frames ahead of the plant. T = 70 ms: 69
    // ahead, more than the chain's queue holds (its publisher must wait instead of losing
    // positions) and more than a stage may send before it wakes the next one
    // (`ipc::qos::MAX_UNWOKEN`), so the batched wake-ups must fire mid-batch.
    let _g = pipeline_lock();
    let s = Scratch::new("t20");
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/case1.toml"),
    )
    .unwrap();
    for (period_s, decimation) in [("0.02", 20u64), ("0.07", 70)] {
        let cfg = s.join(&format!("t{period_s}.toml"));
        std::fs::write(
            &cfg,
            format!("{text}\n[rates]\ncontroller_period_s = {period_s}\n"),
        )
        .unwrap();
        let sim = s.join(&format!("sim-{period_s}"));
        let o = run_hil(&["sim", "--config", &cfg, "--no-record", "--out", &sim]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let run = s.join(&format!("run-{period_s}"));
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
        assert_eq!(
            v.trajectory_digest,
            sim_summary(&sim).trajectory_digest,
            "T = {period_s} s"
        );
        assert_eq!(v.recording.as_ref().map(|r| r.dropped), Some(0));
        let controller_frames = 15_000u64.div_ceil(decimation);
        assert_eq!(
            v.monitor.samples_per_topic["command"],
            controller_frames + 1
        );
        assert_eq!(
            latency_count(&v, "hop_controller_actuator"),
            controller_frames
        );
        assert_clean(&v);
    }
}

#[test]
fn a_lockstep_run_keeps_off_the_cores_of_a_real_time_run() {
    let _g = pipeline_lock();
    let s = Scratch::new("rt-cores");
    let cores = runtime::sched::allowed_cores();
    let rt_out = s.join("rt");
    let base = s.ipc_base();
    // Its misses do not matter here: it runs beside another run on purpose.
    let mut rt = spawn_hil(&[
        "run",
        "--mode",
        "realtime",
        "--duration",
        "3",
        "--max-misses",
        "3000",
        "--no-record",
        "--out",
        &rt_out,
        "--ipc-base",
        &base,
    ]);
    // The launcher holds its stages' cores before it starts them.
    wait_for_process(&mut rt, "plant-proc", &rt_out);
    let v = short_lockstep_run(&s, "lockstep");
    let still_running = rt.try_wait().expect("poll hil").is_none();
    let _ = rt.wait();
    assert!(
        still_running,
        "the real-time run ended before the lockstep run"
    );
    // Real time pins its stages to core 0 by default; the lockstep chain takes another
    // core, or none when there is no other: a one-core machine, or other runs on this
    // machine (another test suite) holding the rest, which the run must say.
    assert_ne!(v.chain_core, Some(0), "cores {cores:?}");
    if cores.len() > 1 && v.chain_core.is_none() {
        assert!(
            v.warnings
                .iter()
                .any(|w| w.contains("other runs on this machine hold every core")),
            "cores {cores:?}: unpinned without saying why: {:?}",
            v.warnings
        );
    }
    assert_clean(&v);
}
