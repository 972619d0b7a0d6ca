//! Recordings read back with rerun's own code (rerun-sdk 0.36.3, the version of the Rust
//! crate): every documented entity, one alpha row per frame, values equal to
//! trajectory.csv, a valid file even when the run ends early, nothing dropped in lockstep.

use hil_tests::*;
use std::os::unix::process::CommandExt;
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
    let rec = v.recording.as_ref().expect("recording");
    assert_eq!(rec.dropped, 0, "{rec:?}");
    assert_eq!(rec.rows, 6000);
    assert!(rec.complete);
    for t in ["state", "measurement", "surfaces"] {
        assert_eq!(rec.samples_per_topic[t], 6001, "{t}: {rec:?}");
    }
    // Lockstep: fresh commands only, one per controller frame, and the FINAL marker.
    assert_eq!(rec.samples_per_topic["command"], 601, "{rec:?}");
    assert!(rec.file.as_deref().unwrap().ends_with("run.rrd"));
    let c = check_recording(&out, &["--latency"]);
    assert_eq!(c["frames"], 6000);
}

#[test]
fn hil_sim_records_the_same_entities() {
    let _g = pipeline_lock();
    let s = Scratch::new("rec-sim");
    let out = sim_in(&s, "sim", &["--scenario", "sensor_noise"]);
    assert_eq!(sim_summary(&out).recording.map(|r| r.dropped), Some(0));
    assert_eq!(check_recording(&out, &[])["frames"], 15000);
    // hil sim sends its frames in batches of 32: a run whose last batch is partial (1013 =
    // 31 x 32 + 21 frames) still records every frame, none lost behind the FINAL markers.
    let odd = sim_in(
        &s,
        "odd",
        &["--scenario", "case1", "--set", "duration_s=1.013"],
    );
    let rec = sim_summary(&odd).recording.expect("recording");
    assert_eq!(
        (rec.rows, rec.dropped, rec.complete),
        (1013, 0, true),
        "{rec:?}"
    );
    assert_eq!(check_recording(&odd, &[])["frames"], 1013);
    // A real-time scenario simulated in one process is recorded like any other (its
    // recorder drops nothing, and wakes by events, not the futex): the recorder once
    // refused it, its ports opened to drop the oldest while hil sim's lose nothing.
    let rt = sim_in(
        &s,
        "realtime",
        &[
            "--scenario",
            "case1",
            "--set",
            "duration_s=1",
            "--set",
            "pipeline.mode=\"realtime\"",
        ],
    );
    let rec = sim_summary(&rt).recording.expect("recording");
    assert_eq!(
        (rec.rows, rec.dropped, rec.complete),
        (1000, 0, true),
        "{rec:?}"
    );
    // --no-record writes nothing.
    let none = sim_in(&s, "none", &["--scenario", "case3", "--no-record"]);
    assert!(!std::path::Path::new(&none).join("run.rrd").exists());
    assert!(sim_summary(&none).recording.is_none());
}

#[test]
fn the_file_is_compressed_on_request_and_reads_back_the_same() {
    let _g = pipeline_lock();
    let s = Scratch::new("rec-lz4");
    let mut sizes = Vec::new();
    for c in ["off", "lz4"] {
        let out = sim_in(
            &s,
            c,
            &[
                "--scenario",
                "case1",
                "--set",
                "duration_s=2",
                "--rrd-compression",
                c,
            ],
        );
        assert_eq!(check_recording(&out, &[])["frames"], 2000, "{c}");
        sizes.push(
            std::fs::metadata(std::path::Path::new(&out).join("run.rrd"))
                .unwrap()
                .len(),
        );
    }
    // Measured: 12.2 MB against 6.2 MB for the whole of case1.
    assert!(
        (sizes[1] as f64) < 0.8 * sizes[0] as f64,
        "LZ4 {} B, off {} B",
        sizes[1],
        sizes[0]
    );
}

#[test]
fn a_recording_that_cannot_be_written_fails_the_command_and_says_why() {
    let _g = pipeline_lock();
    let s = Scratch::new("rec-full");
    for cmd in ["sim", "run"] {
        let out = s.join(cmd);
        let o = run_hil(&[
            cmd,
            "--scenario",
            "case1",
            "--set",
            "duration_s=1",
            "--record",
            "/dev/full",
            "--out",
            &out,
            "--ipc-base",
            &s.ipc_base(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{cmd}: {err}");
        assert!(
            err.contains("/dev/full") && err.contains("No space left on device"),
            "{cmd}: {err}"
        );
        if cmd == "run" {
            // The run's table does not pass a failed recording off as a live-only one.
            let stdout = String::from_utf8_lossy(&o.stdout);
            assert!(
                stdout.contains("recording FAILED (recorder exited with code 1)"),
                "{stdout}"
            );
        }
    }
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
    assert_eq!(v.status, Status::Aborted);
    assert!(
        v.reason.as_deref().unwrap().contains("SIGINT"),
        "{:?}",
        v.reason
    );
    let c = check_recording(&out, &["--partial"]);
    let frames = c["frames"].as_u64().unwrap();
    assert!(frames > 1000 && frames < 10_000, "{frames} frames recorded");
}

/// A viewer (rerun's own CLI, saving what it receives); its process group is killed on
/// drop (the venv's `rerun` is a Python wrapper around the real binary).
struct Viewer(std::process::Child);

impl Drop for Viewer {
    fn drop(&mut self) {
        // SAFETY: signalling the process group of our own child.
        unsafe { libc::kill(-(self.0.id() as i32), libc::SIGKILL) };
        let _ = self.0.wait();
    }
}

#[test]
fn connect_streams_the_run_to_a_running_viewer() {
    let _g = pipeline_lock();
    let s = Scratch::new("rec-connect");
    let out = s.join("run");
    let saved = s.join("viewer.rrd");
    // A free port: bind to 0 and let it go (the viewer binds it right after).
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let rerun = std::path::Path::new(&python()).with_file_name("rerun");
    let _viewer = Viewer(
        std::process::Command::new(&rerun)
            .args(["--port", &port.to_string(), "--save", &saved])
            .process_group(0)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("start rerun --save"),
    );
    let t = std::time::Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "the viewer never listened on {port}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let o = run_hil(&[
        "run",
        "--scenario",
        "case3",
        "--duration",
        "3",
        "--connect",
        &url,
        "--no-record",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(!std::path::Path::new(&out).join("run.rrd").exists());
    // The viewer writes as it receives; wait until the file stops growing.
    let size = || std::fs::metadata(&saved).map(|m| m.len()).unwrap_or(0);
    let (mut last, t) = (u64::MAX, std::time::Instant::now());
    while size() != last || size() == 0 {
        last = size();
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "the viewer received nothing"
        );
        std::thread::sleep(Duration::from_millis(300));
    }
    let c = check_recording(&out, &["--latency", "--streamed", &saved]);
    assert_eq!(c["frames"], 3000, "{c}");
}

#[test]
fn spawn_starts_the_viewer_on_path_and_streams_to_it() {
    let _g = pipeline_lock();
    let s = Scratch::new("rec-spawn");
    let out = s.join("run");
    let saved = s.join("spawned.rrd");
    // rerun's spawn uses the viewer's default port; with another viewer on it the run would
    // stream there instead.
    assert!(
        std::net::TcpListener::bind("127.0.0.1:9876").is_ok(),
        "port 9876 is taken (a rerun viewer running?): this test needs it free"
    );
    // A `rerun` on PATH that is rerun's own CLI saving what it receives instead of opening
    // a window (no display on CI machines).
    let shim_dir = s.join("bin");
    std::fs::create_dir_all(&shim_dir).unwrap();
    let real = std::path::Path::new(&python()).with_file_name("rerun");
    let shim = std::path::Path::new(&shim_dir).join("rerun");
    std::fs::write(
        &shim,
        format!(
            "#!/bin/sh\nexec '{}' --save '{saved}' \"$@\"\n",
            real.display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&shim, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let path = format!("{shim_dir}:{}", std::env::var("PATH").unwrap_or_default());
    let o = hil()
        .env("PATH", path)
        .args([
            "run",
            "--scenario",
            "case3",
            "--duration",
            "3",
            "--spawn",
            "--no-record",
            "--out",
            &out,
            "--ipc-base",
            &s.ipc_base(),
        ])
        .output()
        .unwrap();
    let size = || std::fs::metadata(&saved).map(|m| m.len()).unwrap_or(0);
    let (mut last, t) = (u64::MAX, std::time::Instant::now());
    while o.status.success() && (size() != last || size() == 0) {
        last = size();
        if t.elapsed() > Duration::from_secs(20) {
            break;
        }
        std::thread::sleep(Duration::from_millis(300));
    }
    // The spawned viewer outlives the run, as a user's would: stop it.
    while let Some(pid) = find_process("rerun", &saved) {
        // SAFETY: signalling the viewer this test started.
        unsafe { libc::kill(pid, libc::SIGKILL) };
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(size() > 0, "the spawned viewer received nothing");
    let c = check_recording(&out, &["--streamed", &saved]);
    assert_eq!(c["frames"], 3000, "{c}");
}

/// The surface instruments are in the recording as in the summary: under the seed's law
/// the seed's actuators (case1_act40, and delay_100ms_comp's 100 ms before them) drive the surfaces into a limit
/// cycle the recording logs for the same surfaces the summary flags; case1 (ideal
/// actuators) has none in either.
#[test]
fn limit_cycles_are_in_the_recording_as_in_the_summary() {
    let _g = pipeline_lock();
    let s = Scratch::new("rec-lc");
    for (scenario, cycles) in [
        ("case1_act40", true),
        ("delay_100ms_comp", true),
        ("case1", false),
    ] {
        // The seed's law: case1_act40's own (INDI) has no limit cycle.
        let out = sim_in(
            &s,
            scenario,
            &[
                "--scenario",
                scenario,
                "--set",
                "controller.law=\"shin_kim\"",
            ],
        );
        let v = sim_summary(&out);
        let sf = &v.flight.surfaces;
        let flagged: Vec<&str> = [
            ("aileron", sf.aileron),
            ("elevator", sf.elevator),
            ("rudder", sf.rudder),
        ]
        .iter()
        .filter(|(_, u)| u.oscillation.limit_cycle)
        .map(|(n, _)| *n)
        .collect();
        assert_eq!(!flagged.is_empty(), cycles, "{scenario}: {sf:?}");
        let c = check_recording(&out, &[]);
        let logged: Vec<&str> = c["limit_cycles"]
            .as_array()
            .expect("limit_cycles")
            .iter()
            .filter_map(|v| v.as_str())
            .collect();
        assert_eq!(logged, flagged, "{scenario}: {c}");
    }
}

/// Two lockstep recordings of the same scenario, seed and build compare equal with rerun's
/// own `rerun rrd compare` (chunks end at fixed frames, not on the wall clock; `--unordered`,
/// as rerun advises: the order of chunks from rerun's batcher and from the frames differs
/// run to run; the `wall_time` timeline is the one wall-clock column left in `run.rrd`,
/// ignored by name; latency and misses are in `run.timing.rrd`). A changed gain does not.
#[test]
fn two_lockstep_recordings_of_one_scenario_compare_equal_with_rerun() {
    let _g = pipeline_lock();
    let s = Scratch::new("rec-compare");
    let run = |tag: &str, extra: &[&str]| {
        let out = s.join(tag);
        let mut args = vec![
            "run",
            "--scenario",
            "case1",
            "--duration",
            "6",
            "--out",
            &out,
        ];
        args.extend_from_slice(extra);
        let base = s.ipc_base();
        args.extend(["--ipc-base", &base]);
        let o = run_hil(&args);
        assert!(o.status.success(), "{}", why_failed(&out));
        format!("{out}/run.rrd")
    };
    let (a, b) = (run("a", &[]), run("b", &[]));
    let c = run("c", &["--set", "controller.k1=[0.91,0.9,0.9]"]);
    let rerun = std::path::Path::new(&python()).with_file_name("rerun");
    let compare = |x: &str, y: &str| {
        std::process::Command::new(&rerun)
            .args([
                "rrd",
                "compare",
                "--unordered",
                "--ignore-timeline",
                "wall_time",
                x,
                y,
            ])
            .output()
            .unwrap()
    };
    let o = compare(&a, &b);
    assert!(
        o.status.success(),
        "{}",
        &String::from_utf8_lossy(&o.stderr)[..4000.min(o.stderr.len())]
    );
    assert!(
        !compare(&a, &c).status.success(),
        "a changed gain compares equal"
    );
    // The timing files are the same recording as their flights', with the latency.
    check_recording(&s.join("a"), &["--latency"]);
}
