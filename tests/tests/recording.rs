//! Recordings read back with rerun's own code (rerun-sdk 0.36.3, the version of the Rust
//! crate): every documented entity, one alpha row per frame, values equal to
//! trajectory.csv, a valid file even when the run ends early, nothing dropped in lockstep.

use hil_tests::*;
use std::time::Duration;

#[test]
fn a_lockstep_run_records_every_frame_and_reads_back() {
    let _g = pipeline_lock();
    let s = Scratch::new("rec-run");
    let out = s.join("run");
    let o = run_hil(&[
        "run",
        "--scenario",
        "case1",
        "--duration",
        "6",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let v = summary(&out);
    let rec = &v["recording"];
    assert_eq!(rec["dropped"], 0, "{rec}");
    assert_eq!(rec["rows"], 6000);
    assert_eq!(rec["complete"], true);
    for t in ["state", "measurement", "command", "surfaces"] {
        assert_eq!(rec["samples_per_topic"][t], 6001, "{t}: {rec}");
    }
    assert!(rec["file"].as_str().unwrap().ends_with("run.rrd"));
    let c = check_recording(&out, &["--latency"]);
    assert_eq!(c["frames"], 6000);
}

#[test]
fn hil_sim_records_the_same_entities() {
    let _g = pipeline_lock();
    let s = Scratch::new("rec-sim");
    let out = s.join("sim");
    let o = run_hil(&[
        "sim",
        "--scenario",
        "sensor_noise",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(summary(&out)["recording"]["dropped"], 0);
    assert_eq!(check_recording(&out, &[])["frames"], 15000);
    // --no-record writes nothing.
    let none = s.join("none");
    let o = run_hil(&[
        "sim",
        "--scenario",
        "case3",
        "--no-record",
        "--out",
        &none,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success());
    assert!(!std::path::Path::new(&none).join("run.rrd").exists());
    assert!(summary(&none)["recording"].is_null());
}

#[test]
fn an_interrupted_run_leaves_a_valid_recording_up_to_that_point() {
    let _g = pipeline_lock();
    let s = Scratch::new("rec-int");
    let out = s.join("int");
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
    std::thread::sleep(Duration::from_millis(2500));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(h.id() as i32, libc::SIGINT) };
    let st = h.wait().unwrap();
    assert!(!st.success());
    let v = summary(&out);
    assert_eq!(v["status"], "aborted");
    assert!(
        v["reason"].as_str().unwrap().contains("SIGINT"),
        "{}",
        v["reason"]
    );
    let c = check_recording(&out, &["--partial"]);
    let frames = c["frames"].as_u64().unwrap();
    assert!(frames > 1000 && frames < 10_000, "{frames} frames recorded");
}
