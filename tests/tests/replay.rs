//! `hil replay` of process-set runs: the controller's recorded inputs replay to the commands
//! the controller process computed, bit for bit, in lockstep and in real time with deadline
//! misses.

use hil_tests::*;
use std::time::Duration;

fn replay(run: &str, out: &str) -> serde_json::Value {
    let o = run_hil(&["replay", run, "--out", out, "--json"]);
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(o.status.code(), Some(0), "{text}");
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {text}"))
}

/// The controller's input is the sensor's output, not the state: with sensor noise a replay
/// that fed anything else would differ at the first step after trim.
#[test]
fn a_lockstep_run_with_sensor_noise_replays_bit_for_bit() {
    let _g = pipeline_lock();
    let s = Scratch::new("replay-ls");
    let out = s.join("run");
    let o = run_hil(&[
        "run",
        "--scenario",
        "sensor_noise_f16_act",
        "--duration",
        "3",
        "--no-record",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success(), "{}", why_failed(&out));
    let csv = std::fs::read_to_string(std::path::Path::new(&out).join("trajectory.csv")).unwrap();
    let (alpha, measured) = (rundir::Column::State(1), rundir::Column::Measured(1));
    let t = rundir::Trajectory::parse(&csv, &[alpha, measured]).unwrap();
    let y = t.get(measured).unwrap();
    // Every frame's measurement is on record (the monitor waits for it).
    assert!(y.iter().all(|v| v.is_finite()), "a measurement missing");
    let noisy = t
        .get(alpha)
        .unwrap()
        .iter()
        .zip(y)
        .filter(|(x, y)| x != y)
        .count();
    assert!(
        noisy > 2900,
        "the measurements carry the noise: {noisy} of 3000 differ"
    );
    let j = replay(&out, &s.join("replay"));
    assert_eq!(j["identical"], true, "{j}");
    assert_eq!(j["steps"], 300, "{j}");
}

/// A controller stopped for 150 ms mid-run makes the plant miss frames (held positions)
/// and the controller catch up on its queue; the commands it computed are replayed all the
/// same, bit for bit. The stop guarantees the misses whatever the machine does.
#[test]
fn a_real_time_run_with_misses_replays_bit_for_bit() {
    let _g = pipeline_lock();
    let s = Scratch::new("replay-rt");
    let out = s.join("rt");
    let mut h = hil()
        .args([
            "run",
            "--scenario",
            "case1",
            "--mode",
            "realtime",
            "--duration",
            "3",
            "--set",
            "pipeline.abort_after_consecutive_misses=10000",
            "--set",
            "pipeline.max_misses=100000",
            "--no-record",
            "--out",
            &out,
            "--ipc-base",
            &s.ipc_base(),
        ])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pid = wait_for_process(&mut h, "controller-proc", &out);
    wait_until_flying(&mut h, &out);
    std::thread::sleep(Duration::from_millis(500));
    // SAFETY: stopping and continuing a process of our own run.
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(150));
    unsafe { libc::kill(pid, libc::SIGCONT) };
    let (_, _) = wait_exit(&mut h, Duration::from_secs(30));
    let v = summary(&out);
    assert_eq!(v.status, Status::Completed, "{:?}", v.reason);
    assert!(v.deadline.misses >= 100, "{} misses", v.deadline.misses);
    let j = replay(&out, &s.join("replay"));
    assert_eq!(j["identical"], true, "{j}");
    let steps = j["steps"].as_u64().unwrap();
    assert!(steps > 250, "{j}");
    assert!(shm_files(v.run_id).is_empty());
}

/// `hil replay RUN --controller external`: the user's controller build, attached as to a
/// `hil run`, against a run it flew. The same build answers every recorded step bit for
/// bit; another implementation of the same law (the Python twin of the Rust PD example)
/// differs in the last bits and passes with a tolerance; nobody attaching is bad input.
/// Nothing of the replay's domain is left behind.
#[test]
fn an_external_controller_is_regression_tested_against_a_recorded_run() {
    use std::process::{Command, Stdio};
    let _g = pipeline_lock();
    let s = Scratch::new("replay-ext");
    let pd_rs = || Command::new(bin_dir().join("examples").join("pd_controller"));
    // The recorded run: the Rust PD flies 3 s of case1 in lockstep.
    let run = s.join("run");
    let mut h = spawn_hil(&[
        "run",
        "--scenario",
        "case1",
        "--duration",
        "3",
        "--controller",
        "external",
        "--no-record",
        "--out",
        &run,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    let c = pd_rs().arg(&run).status().unwrap();
    let (st, _) = wait_exit(&mut h, Duration::from_secs(60));
    assert!(st.success() && c.success(), "{}", why_failed(&run));
    let base = s.ipc_base();
    let replay_with = |client: &mut Command, out: &str, tol: &[&str]| {
        let mut args = vec![
            "replay",
            &run,
            "--controller",
            "external",
            "--out",
            out,
            "--json",
        ];
        args.extend(["--ipc-base", &base]);
        args.extend(tol);
        let h = hil().args(&args).stdout(Stdio::piped()).spawn().unwrap();
        let cs = client.arg(out).status().unwrap();
        let o = h.wait_with_output().unwrap();
        assert!(cs.success());
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (o.status.code(), j)
    };
    let (code, j) = replay_with(&mut pd_rs(), &s.join("same"), &[]);
    assert_eq!(code, Some(0), "{j}");
    assert_eq!(j["identical"], true, "{j}");
    assert_eq!(j["steps"], 300, "{j}");
    assert_eq!(j["controller"], "external pd-controller-rs", "{j}");
    let py = || {
        let mut c = Command::new(python());
        c.arg(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../examples/python/pd_controller.py"),
        );
        c
    };
    let (code, j) = replay_with(&mut py(), &s.join("python"), &[]);
    assert_eq!(code, Some(1), "{j}");
    assert!(j["first_divergence"]["frame"].is_u64(), "{j}");
    let (code, j) = replay_with(&mut py(), &s.join("python-tol"), &["--tol", "*=1e-9"]);
    assert_eq!(code, Some(0), "{j}");
    assert_eq!(j["within_tolerance"], true, "{j}");
    let o = run_hil(&[
        "replay",
        &run,
        "--controller",
        "external",
        "--attach-timeout",
        "0.5",
        "--out",
        &s.join("nobody"),
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no external controller attached within 0.5 s")
    );
    // Run domains are directories under the base (its lock file is not one).
    let left: Vec<_> = std::fs::read_dir(s.ipc_base())
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.is_dir())
                .collect()
        })
        .unwrap_or_default();
    assert!(left.is_empty(), "{left:?}");
}
