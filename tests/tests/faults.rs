//! Every failure a peer or the machine can cause ends in a clear message, a non-zero exit
//! and intact files: a peer that dies or hangs, a diverging plant, a full disk, an
//! overloaded machine. (Bad input is `bad_input.rs`.)

use hil::accounting::Absence;
use hil_tests::*;
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

/// SIGKILL and SIGTERM of every child, in lockstep and real time, early and late in the
/// run: the launcher stops the rest within a second, names the child and the signal,
/// writes an aborted summary, keeps readable latency logs (and recording), and leaves no
/// shared memory; the next run starts cleanly.
#[test]
fn a_dying_peer_aborts_the_run_cleanly_and_names_itself() {
    let _g = pipeline_lock();
    let s = Scratch::new("die");
    let mut n = 0;
    for mode in ["lockstep", "realtime"] {
        for (sig, signame) in [(libc::SIGKILL, "SIGKILL"), (libc::SIGTERM, "SIGTERM")] {
            for child in ["plant", "sensor", "controller", "actuator"] {
                // Alternate early and late kills over the matrix.
                n += 1;
                let late = n % 2 == 0;
                let out = s.join(&format!("{mode}-{signame}-{child}"));
                // Lockstep runs ~50x real time: long enough that the late kill (1.5 s) lands mid-run.
                let duration = if mode == "lockstep" { "3600" } else { "4" };
                let mut h = hil()
                    .args([
                        "run",
                        "--scenario",
                        "case1",
                        "--mode",
                        mode,
                        "--duration",
                        duration,
                        "--out",
                        &out,
                        "--ipc-base",
                        &s.ipc_base(),
                    ])
                    .stdout(Stdio::null())
                    .stderr(Stdio::null())
                    .spawn()
                    .unwrap();
                let bin = format!("{child}-proc");
                let pid = wait_for_process(&mut h, &bin, &out);
                // Count from the first frames, not from the process start: under load the
                // set can take longer than an early kill's wait to connect, and a run killed
                // before its first frame has nothing to read back.
                wait_until_flying(&mut h, &out);
                let wait = if late { 1500 } else { 250 };
                std::thread::sleep(Duration::from_millis(wait));
                // SAFETY: signalling a process of our own run by pid.
                unsafe { libc::kill(pid, sig) };
                let (st, took) = wait_exit(&mut h, Duration::from_secs(5));
                let case = format!(
                    "{mode} {signame} {child} {}",
                    if late { "late" } else { "early" }
                );
                assert!(!st.success(), "{case}");
                assert!(took < Duration::from_secs(1), "{case}: hil took {took:?}");
                let v = summary(&out);
                assert_eq!(v.status, Status::Aborted, "{case}");
                let reason = v.reason.as_deref().unwrap();
                assert!(reason.contains(&bin), "{case}: {reason}");
                match sig {
                    libc::SIGKILL => assert!(reason.contains("SIGKILL"), "{case}: {reason}"),
                    _ => assert!(reason.contains("stopped by SIGTERM"), "{case}: {reason}"),
                }
                let id = &v.run_id;
                assert!(shm_files(id).is_empty(), "{case}: {:?}", shm_files(id));
                assert!(v.leftover_files.is_empty(), "{case}");
                // What was written up to the abort is readable.
                let c = std::process::Command::new(python())
                    .arg(script("check_latency.py"))
                    .arg(&out)
                    .output()
                    .unwrap();
                assert!(
                    c.status.success(),
                    "{case}: {}",
                    String::from_utf8_lossy(&c.stdout)
                );
                if mode == "realtime" && sig == libc::SIGKILL {
                    check_recording(&out, &["--partial"]);
                }
            }
        }
    }
    next_run_is_clean(&s, "next");
}

fn config_with(s: &Scratch, name: &str, scenario: &str, extra: &str) -> String {
    let text = scenario_text(scenario) + extra;
    let path = s.path.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

fn scenario_text(name: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("scenarios")
        .join(format!("{name}.toml"));
    std::fs::read_to_string(p).unwrap()
}

#[test]
fn a_hung_peer_is_caught_by_the_watchdog_in_lockstep() {
    let _g = pipeline_lock();
    let s = Scratch::new("hang-ls");
    let cfg = config_with(&s, "wd", "case1", "\n[pipeline]\nwatchdog_s = 1.0\n");
    for child in ["plant", "sensor", "controller", "actuator"] {
        let out = s.join(&format!("ls-{child}"));
        let mut h = hil()
            .args([
                "run",
                "--config",
                &cfg,
                // Long enough at lockstep speed (~50x) that the stop lands mid-run.
                "--duration",
                "3600",
                "--no-record",
                "--out",
                &out,
                "--ipc-base",
                &s.ipc_base(),
            ])
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        let bin = format!("{child}-proc");
        let pid = wait_for_process(&mut h, &bin, &out);
        std::thread::sleep(Duration::from_millis(500));
        // SAFETY: stopping a process of our own run.
        unsafe { libc::kill(pid, libc::SIGSTOP) };
        let (st, took) = wait_exit(&mut h, Duration::from_secs(6));
        // SAFETY: as above; the launcher has killed it already, this only tidies up.
        unsafe { libc::kill(pid, libc::SIGCONT) };
        assert!(!st.success(), "{bin}");
        assert!(
            took < Duration::from_secs(3),
            "{bin}: watchdog 1 s, took {took:?}"
        );
        let v = summary(&out);
        assert_eq!(v.status, Status::Aborted, "{bin}");
        let reason = v.reason.as_deref().unwrap();
        // Named from its process state, not from which output lags: a stage stopped
        // between publishing and waking its successor leaves the successor behind.
        assert!(
            reason.contains("watchdog")
                && reason.contains(&format!(
                    "{bin} is not answering: its process is stopped (SIGSTOP or a debugger)"
                )),
            "{bin}: {reason}"
        );
        assert!(shm_files(v.run_id).is_empty());
    }
}

#[test]
fn a_hung_peer_in_real_time_holds_the_last_positions_then_aborts() {
    let _g = pipeline_lock();
    let s = Scratch::new("hang-rt");
    let cfg = config_with(
        &s,
        "rt",
        "case1",
        "\n[pipeline]\nmode = \"realtime\"\nabort_after_consecutive_misses = 300\nmax_misses = 1000\n",
    );
    let out = s.join("rt");
    let mut h = hil()
        .args([
            "run",
            "--config",
            &cfg,
            "--duration",
            "10",
            "--out",
            &out,
            "--ipc-base",
            &s.ipc_base(),
        ])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let pid = wait_for_process(&mut h, "actuator-proc", &out);
    std::thread::sleep(Duration::from_millis(1500));
    // SAFETY: stopping a process of our own run.
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    let (st, _) = wait_exit(&mut h, Duration::from_secs(8));
    assert!(!st.success());
    let v = summary(&out);
    assert_eq!(v.status, Status::Aborted);
    let reason = v.reason.as_deref().unwrap();
    assert!(
        reason.contains("plant-proc")
            && reason.contains("300 consecutive deadline misses")
            && reason.contains("the chain stops at actuator-proc: its process is stopped"),
        "{reason}"
    );
    let misses = v.deadline.misses;
    assert!(misses >= 300, "{misses}");
    assert!(
        misses_by(&v, hil::summary::MissCause::NoPositions) > 0,
        "{:?}",
        v.deadline.causes
    );
    // Hold-last-value: over the missed frames the applied surfaces do not move.
    let csv = std::fs::read_to_string(Path::new(&out).join("trajectory.csv")).unwrap();
    let elevator = rundir::Column::Position(rundir::trajectory::Surface::Elevator);
    let t = rundir::Trajectory::parse(&csv, &[elevator]).unwrap();
    let positions = t.get(elevator).unwrap();
    let tail = &positions[positions.len() - 100..];
    assert!(tail.windows(2).all(|w| w[0] == w[1]), "held positions");
    assert!(shm_files(v.run_id).is_empty());
}

/// The plant is the timing master: whatever a downstream stage does, it keeps its frames.
/// Each of the three stops by SIGSTOP ten times, at different points of the run, while both
/// cores are busy; every time the plant goes on missing frames (held positions,
/// `no_positions`) and ends the run by its own consecutive-miss rule, never the launcher's
/// watchdog (which is set long enough that it cannot fire first).
#[test]
fn a_stopped_stage_never_stalls_the_real_time_plant() {
    let _g = pipeline_lock();
    let s = Scratch::new("stop-loop");
    let cfg = config_with(
        &s,
        "rt",
        "case1",
        "\n[pipeline]\nmode = \"realtime\"\nabort_after_consecutive_misses = 100\nmax_misses = 100000\nwatchdog_s = 30.0\n",
    );
    let _load = Load::every_core();
    for stage in ["sensor", "controller", "actuator"] {
        for i in 0..10u64 {
            let case = format!("{stage} stop {i}");
            let out = s.join(&format!("{stage}-{i}"));
            let mut h = hil()
                .args([
                    "run",
                    "--config",
                    &cfg,
                    "--duration",
                    "60",
                    "--no-record",
                    "--out",
                    &out,
                    "--ipc-base",
                    &s.ipc_base(),
                ])
                .stdout(Stdio::null())
                .spawn()
                .unwrap();
            let bin = format!("{stage}-proc");
            let pid = wait_for_process(&mut h, &bin, &out);
            wait_until_flying(&mut h, &out);
            // At a different point of the run and of the frame each time.
            std::thread::sleep(Duration::from_millis(100 + 37 * i));
            // SAFETY: stopping a process of our own run.
            unsafe { libc::kill(pid, libc::SIGSTOP) };
            let (st, _) = wait_exit(&mut h, Duration::from_secs(40));
            // SAFETY: as above; the launcher has killed it already, this only tidies up.
            unsafe { libc::kill(pid, libc::SIGCONT) };
            assert!(!st.success(), "{case}");
            let v = summary(&out);
            assert_eq!(v.status, Status::Aborted, "{case}");
            let reason = v.reason.as_deref().unwrap();
            assert!(
                reason.contains("plant-proc")
                    && reason.contains("consecutive deadline misses")
                    && reason
                        .contains(&format!("the chain stops at {bin}: its process is stopped"))
                    && !reason.contains("watchdog"),
                "{case}: {reason}"
            );
            assert!(
                misses_by(&v, hil::summary::MissCause::NoPositions) > 0,
                "{case}: {:?}",
                v.deadline.causes
            );
            assert_misses_explained(&v);
            // The plant gave up, and its report still counts the frames it ran (with 0 an
            // accounting made of the frames the monitor rebuilt found surplus samples).
            let plant = report(&v, Process::Plant);
            assert!(
                plant.frames >= v.monitor.frames_seen && plant.frames > 0,
                "{case}: plant reported {} frames, the monitor rebuilt {}",
                plant.frames,
                v.monitor.frames_seen
            );
            assert_accounted(&v, &[]);
            assert!(shm_files(v.run_id).is_empty(), "{case}");
        }
    }
}

/// A stage paused for 300 ms in real time (SIGSTOP, then SIGCONT) loses more than its
/// queue holds: it skips frames, and so do the stages after it. The run completes, and
/// every measurement adds up, each frame skipped counted against the stage that skipped it
/// and each missed turnaround against the deadline.
#[test]
fn frames_a_paused_stage_skips_are_accounted_for() {
    let _g = pipeline_lock();
    let s = Scratch::new("pause");
    let cfg = config_with(
        &s,
        "rt",
        "case1",
        "\n[pipeline]\nmode = \"realtime\"\nabort_after_consecutive_misses = 3000\nmax_misses = 100000\n",
    );
    for stage in ["sensor", "controller", "actuator"] {
        let out = s.join(stage);
        let mut h = hil()
            .args([
                "run",
                "--config",
                &cfg,
                "--duration",
                "3",
                "--no-record",
                "--out",
                &out,
                "--ipc-base",
                &s.ipc_base(),
            ])
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        let bin = format!("{stage}-proc");
        let pid = wait_for_process(&mut h, &bin, &out);
        wait_until_flying(&mut h, &out);
        std::thread::sleep(Duration::from_millis(500));
        // SAFETY: pausing and resuming a process of our own run.
        unsafe { libc::kill(pid, libc::SIGSTOP) };
        std::thread::sleep(Duration::from_millis(300));
        // SAFETY: as above.
        unsafe { libc::kill(pid, libc::SIGCONT) };
        let (st, _) = wait_exit(&mut h, Duration::from_secs(20));
        let v = summary(&out);
        assert_eq!(v.status, Status::Completed, "{stage}: {:?}", v.reason);
        assert!(st.success(), "{stage}: within its miss budget");
        let skipped = report(&v, Process::Actuator).inbox.skipped;
        assert!(skipped > 0, "{stage}: the actuator skipped nothing");
        let by = match stage {
            "sensor" => Absence::SkippedBySensor,
            "controller" => Absence::SkippedByController,
            _ => Absence::SkippedByActuator,
        };
        let a = &v.accounting;
        let cause = |m: &str| a[m].missing.get(&by).copied().unwrap_or(0);
        let compute = format!("compute_{stage}");
        assert!(cause(&compute) > 0, "{stage}: {:?}", a[&compute]);
        assert!(a["turnaround"].missing.values().sum::<u64>() >= skipped);
        assert_accounted(
            &v,
            &[
                ("turnaround", 3000),
                ("compute_controller", 300),
                ("compute_actuator", 3000),
            ],
        );
        assert_misses_explained(&v);
    }
}

#[test]
fn a_diverging_plant_ends_the_run_as_diverged_with_its_time() {
    let _g = pipeline_lock();
    let s = Scratch::new("diverge");
    let out = s.join("d");
    let o = run_hil(&[
        "run",
        "--scenario",
        "high_alpha_40_hold",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(!o.status.success());
    let v = summary(&out);
    assert_eq!(v.status, Status::Aborted);
    assert_eq!(v.reason.as_deref(), Some("diverged"));
    assert!(v.diverged);
    let t = v.diverged_at_s.unwrap();
    assert!(t > 6.0 && t < 10.0, "{t}");
    assert!(v.diverged_reason.as_deref().unwrap().contains("vt"));
    assert_clean(&v);
}

#[test]
fn a_full_disk_is_reported_and_does_not_disturb_the_run() {
    let _g = pipeline_lock();
    let s = Scratch::new("disk");
    let mnt = s.path.join("tiny");
    std::fs::create_dir_all(&mnt).unwrap();
    let m = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=300k", "tmpfs"])
        .arg(&mnt)
        .status()
        .expect("mount");
    assert!(
        m.success(),
        "this test needs to mount a 300 kB tmpfs (root)"
    );
    struct Unmount<'a>(&'a Path);
    impl Drop for Unmount<'_> {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(self.0).status();
        }
    }
    let _u = Unmount(&mnt);
    let out = mnt.join("run").display().to_string();
    let o = run_hil(&[
        "run",
        "--scenario",
        "case1",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("No space left on device") && stderr.contains("trajectory.csv"),
        "{stderr}"
    );
    // The recording fills the same disk, mid-run, and fails (its log and report are on
    // that disk too, so the launcher can only say how it ended).
    assert!(stderr.contains("recorder exited with code 1"), "{stderr}");
    assert!(!stderr.contains("panicked") && !stdout.contains("panicked"));
    // The chain ran every frame undisturbed: the printed digest is the reference.
    let reference = sim_digest(&s, "case1");
    assert!(
        stdout.contains(&format!("trajectory_digest {reference}")),
        "{stdout}"
    );
    assert!(stdout.contains("status completed"), "{stdout}");
}

/// Shared memory (the samples, and the futex page of the default wake-up) and the event
/// sockets (`pipeline.wait = "event"`, what an external controller's run uses) are the
/// user's alone.
#[test]
fn runs_are_private_to_their_user() {
    for wait in ["auto", "event"] {
        private_run(wait);
    }
}

fn private_run(wait: &str) {
    let _g = pipeline_lock();
    let s = Scratch::new("perm");
    let out = s.join("p");
    let mut h = hil()
        .args([
            "run",
            "--scenario",
            "case1",
            "--mode",
            "realtime",
            "--duration",
            "3",
            // The test is about permissions, not the machine's timer: any number of misses.
            "--max-misses",
            "3000",
            "--no-record",
            "--set",
            &format!("pipeline.wait=\"{wait}\""),
            "--out",
            &out,
            "--ipc-base",
            &s.ipc_base(),
        ])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    use std::os::unix::fs::PermissionsExt;
    // This run's files only (its id names its iceoryx2 directory and its shm prefix).
    let root = std::fs::read_dir(s.ipc_base())
        .unwrap()
        .flatten()
        .find(|e| e.path().is_dir())
        .expect("run dir");
    let prefix = format!("hil{}_", root.file_name().to_string_lossy());
    let mut seen = 0;
    for e in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(&prefix) {
            let mode = e.metadata().unwrap().permissions().mode() & 0o777;
            assert_eq!(mode & 0o077, 0, "{name} is {mode:o}: others could open it");
            seen += 1;
        }
    }
    let mut sockets = 0;
    for e in walk(&root.path()) {
        let mode = std::fs::symlink_metadata(&e).unwrap().permissions().mode() & 0o777;
        if std::fs::symlink_metadata(&e)
            .unwrap()
            .file_type()
            .is_socket()
        {
            assert_eq!(mode & 0o077, 0, "{} is {mode:o}", e.display());
            sockets += 1;
        }
    }
    let (st, _) = wait_exit(&mut h, Duration::from_secs(10));
    let v = summary(&out);
    assert_eq!(v.status, Status::Completed, "{:?}", v.reason);
    assert_misses_explained(&v);
    assert!(st.success());
    assert!(seen > 0, "{wait}: no shared memory of the run seen");
    if wait == "event" {
        assert!(sockets > 0, "no event sockets seen");
    }
}

use std::os::unix::fs::FileTypeExt;

fn walk(p: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(p) {
        for e in rd.flatten() {
            let q = e.path();
            if q.is_dir() {
                out.extend(walk(&q));
            }
            out.push(q);
        }
    }
    out
}

#[test]
fn an_overloaded_machine_counts_misses_and_lockstep_keeps_its_digest() {
    let _g = pipeline_lock();
    let s = Scratch::new("load");
    let reference = sim_digest(&s, "case1");
    // One busy loop per core, at the default policy.
    let _load = Load::every_core();
    let rt = s.join("rt");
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
        &rt,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    let v = summary(&rt);
    assert_eq!(
        v.status,
        Status::Completed,
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(v.frames, 3000);
    assert_misses_explained(&v);
    let ls = s.join("ls");
    let o = run_hil(&[
        "run",
        "--scenario",
        "case1",
        "--mode",
        "lockstep",
        "--no-record",
        "--out",
        &ls,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success());
    assert_eq!(summary(&ls).trajectory_digest, reference);
}
