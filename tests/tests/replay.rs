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
