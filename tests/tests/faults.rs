//! Every failure a user or the machine can cause ends in a clear message, a non-zero exit
//! and intact files: broken configuration, bad command lines, a peer that dies or hangs,
//! a diverging plant, a full disk, an overloaded machine.

use hil_tests::*;
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

const BASE: &str = r#"name = "broken"
duration_s = 1.0
[flight]
vt_ft_s = 600.0
altitude_ft = 10000.0
[manoeuvre]
"#;

/// `(case, file text, what the one-line error must contain)`.
fn broken_configs() -> Vec<(&'static str, String, &'static str)> {
    let with = |extra: &str| format!("{BASE}{extra}\n");
    let replace = |from: &str, to: &str| BASE.replace(from, to);
    vec![
        (
            "unknown top-level field",
            format!("colour = 3\n{BASE}"),
            "unknown field `colour`",
        ),
        (
            "unknown nested field",
            with("[controller]\nk9 = 1.0"),
            "controller.k9",
        ),
        (
            "wrong type",
            replace("vt_ft_s = 600.0", "vt_ft_s = \"fast\""),
            "flight.vt_ft_s",
        ),
        (
            "missing field",
            replace("altitude_ft = 10000.0\n", ""),
            "altitude_ft",
        ),
        ("missing section", replace("[manoeuvre]\n", ""), "manoeuvre"),
        (
            "negative duration",
            replace("duration_s = 1.0", "duration_s = -1.0"),
            "(0, 3600]",
        ),
        (
            "NaN",
            replace("duration_s = 1.0", "duration_s = nan"),
            "finite",
        ),
        (
            "infinity",
            replace("vt_ft_s = 600.0", "vt_ft_s = inf"),
            "flight.vt_ft_s",
        ),
        (
            "period not whole frames",
            with("[rates]\ncontroller_period_s = 0.0105"),
            "whole number of base frames",
        ),
        (
            "gain outside (-1, 1)",
            with("[controller]\nk1 = [0.9, 1.2, 0.9]"),
            "controller.k1[1]",
        ),
        (
            "gain on the open bound",
            with("[controller]\nk2 = [0.8, 0.8, 1.0]"),
            "(-1, 1)",
        ),
        (
            "zero neurons",
            with("[controller.nn1]\nneurons = 0"),
            "controller.nn1.neurons",
        ),
        (
            "negative noise",
            with("[sensor.noise_std]\nalpha_deg = -0.1"),
            "sensor.noise_std.alpha_deg",
        ),
        (
            "delay not whole frames",
            with("[actuator]\ndelay_s = 0.0505"),
            "actuator.delay_s",
        ),
        (
            "adaptation gain 2",
            with("[controller.nn2]\ngain_v = 2.0"),
            "controller.nn2.gain_v",
        ),
        (
            "damage factor above 1",
            with("[[damage]]\nat_s = 0.5\nrudder = 1.5"),
            "damage[0].rudder",
        ),
        (
            "command outside the tables",
            with("alpha = [{ at_s = 0.5, deg = 80.0 }]"),
            "[-10, 45]",
        ),
        (
            "xcg outside [0, 1]",
            replace("altitude_ft = 10000.0", "altitude_ft = 10000.0\nxcg = 2.0"),
            "flight.xcg",
        ),
        (
            "input scale length",
            with("[controller.nn1]\ninput_scale = [1.0, 2.0]"),
            "expected 10 values",
        ),
        (
            "covariance not positive definite",
            with(
                "[sensor.covariance]\nchannels = [\"alpha_deg\", \"q_deg_s\"]\nmatrix = [[1.0, 2.0], [2.0, 1.0]]",
            ),
            "positive definite",
        ),
        (
            "polling in real time",
            with("[pipeline]\nmode = \"realtime\"\nwait = \"poll\""),
            "pipeline.wait",
        ),
        (
            "FIFO priority 0",
            with("[pipeline.realtime]\nfifo_priority = { plant = 0 }"),
            "pipeline.realtime.fifo_priority.plant",
        ),
        ("empty file", String::new(), "empty"),
        (
            "not TOML",
            "this is = = not toml".to_string(),
            "broken.toml:1",
        ),
    ]
}

#[test]
fn broken_configurations_fail_at_load_with_file_field_and_range() {
    let s = Scratch::new("badcfg");
    let mut cases = broken_configs();
    cases.push((
        "file that does not exist",
        String::from("\u{0}missing"),
        "cannot read",
    ));
    cases.push((
        "unreadable file (a directory)",
        String::from("\u{0}dir"),
        "cannot read",
    ));
    assert!(cases.len() >= 20);
    for (what, text, needle) in &cases {
        let file = s.path.join("broken.toml");
        let _ = std::fs::remove_file(&file);
        let _ = std::fs::remove_dir_all(&file);
        match text.as_str() {
            "\u{0}missing" => {}
            "\u{0}dir" => std::fs::create_dir_all(&file).unwrap(),
            t => std::fs::write(&file, t).unwrap(),
        }
        for cmd in ["run", "sim"] {
            let out = s.join(&format!("out-{cmd}"));
            let o = run_hil(&[
                cmd,
                "--config",
                file.to_str().unwrap(),
                "--out",
                &out,
                "--ipc-base",
                &s.ipc_base(),
            ]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{what} ({cmd}): {err}");
            assert!(err.contains("broken.toml"), "{what}: names the file: {err}");
            assert!(err.contains(needle), "{what}: expected {needle:?} in {err}");
            assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
            assert!(!err.contains("panicked"), "{what}: {err}");
            assert!(
                !Path::new(&out).exists(),
                "{what}: nothing written before the config is valid"
            );
            assert!(o.stdout.is_empty(), "{what}: nothing started");
        }
    }
}

#[test]
fn bad_command_lines_are_usage_errors() {
    let s = Scratch::new("badcli");
    let out = s.join("o");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["run", "--scenario", "case9"],
            "known: case1, case2, case3",
        ),
        (
            vec!["run", "--scenario", "case1", "--config", "x.toml"],
            "cannot be used with",
        ),
        (
            vec!["run", "--record", "a.rrd", "--no-record"],
            "cannot be used with",
        ),
        (vec!["run", "--mode", "fast"], "invalid value 'fast'"),
        (
            vec!["run", "--duration", "0.0005", "--out", &out],
            "duration_s",
        ),
        (
            vec!["run", "--out", "/proc/forbidden/dir"],
            "--out: cannot create the output directory /proc/forbidden/dir",
        ),
        (vec!["sim", "--out", "/proc/forbidden/dir"], "--out"),
    ];
    for (args, needle) in cases {
        let o = run_hil(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: expected {needle:?} in {err}"
        );
        assert!(!err.contains("panicked"));
    }
}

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
                let duration = if mode == "lockstep" { "120" } else { "4" };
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
                assert_eq!(v["status"], "aborted", "{case}");
                let reason = v["reason"].as_str().unwrap();
                assert!(reason.contains(&bin), "{case}: {reason}");
                match sig {
                    libc::SIGKILL => assert!(reason.contains("SIGKILL"), "{case}: {reason}"),
                    _ => assert!(reason.contains("stopped by SIGTERM"), "{case}: {reason}"),
                }
                let id = v["run_id"].as_str().unwrap();
                assert!(shm_files(id).is_empty(), "{case}: {:?}", shm_files(id));
                assert!(v["leftover_files"].as_array().unwrap().is_empty(), "{case}");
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
                "120",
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
        assert_eq!(v["status"], "aborted", "{bin}");
        let reason = v["reason"].as_str().unwrap();
        assert!(
            reason.contains("watchdog") && reason.contains(&format!("{bin} is not answering")),
            "{bin}: {reason}"
        );
        assert!(shm_files(v["run_id"].as_str().unwrap()).is_empty());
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
    assert_eq!(v["status"], "aborted");
    let reason = v["reason"].as_str().unwrap();
    assert!(
        reason.contains("plant-proc") && reason.contains("300 consecutive deadline misses"),
        "{reason}"
    );
    let misses = v["deadline"]["misses"].as_u64().unwrap();
    assert!(misses >= 300, "{misses}");
    assert!(
        v["deadline"]["causes"]["no_positions"]
            .as_u64()
            .unwrap_or(0)
            > 0,
        "{}",
        v["deadline"]["causes"]
    );
    // Hold-last-value: over the missed frames the applied surfaces do not move.
    let csv = std::fs::read_to_string(Path::new(&out).join("trajectory.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    let col = csv
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == "elevator_deg")
        .unwrap();
    let tail: Vec<&str> = rows[rows.len() - 100..]
        .iter()
        .map(|r| r.split(',').nth(col).unwrap())
        .collect();
    assert!(tail.windows(2).all(|w| w[0] == w[1]), "held positions");
    assert!(shm_files(v["run_id"].as_str().unwrap()).is_empty());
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
            assert_eq!(v["status"], "aborted", "{case}");
            let reason = v["reason"].as_str().unwrap();
            assert!(
                reason.contains("plant-proc")
                    && reason.contains("consecutive deadline misses")
                    && !reason.contains("watchdog"),
                "{case}: {reason}"
            );
            assert!(
                v["deadline"]["causes"]["no_positions"]
                    .as_u64()
                    .unwrap_or(0)
                    > 0,
                "{case}: {}",
                v["deadline"]["causes"]
            );
            assert_misses_explained(&v);
            assert!(
                shm_files(v["run_id"].as_str().unwrap()).is_empty(),
                "{case}"
            );
        }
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
        "high_alpha_40",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(!o.status.success());
    let v = summary(&out);
    assert_eq!(v["status"], "aborted");
    assert_eq!(v["reason"], "diverged");
    assert_eq!(v["diverged"], true);
    let t = v["diverged_at_s"].as_f64().unwrap();
    assert!(t > 6.0 && t < 10.0, "{t}");
    assert!(v["diverged_reason"].as_str().unwrap().contains("vt"));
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
    assert!(!stderr.contains("panicked") && !stdout.contains("panicked"));
    // The chain ran every frame undisturbed: the printed digest is the reference.
    let reference = sim_digest(&s, "case1");
    assert!(
        stdout.contains(&format!("trajectory_digest {reference}")),
        "{stdout}"
    );
    assert!(stdout.contains("status completed"), "{stdout}");
}

#[test]
fn runs_are_private_to_their_user() {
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
    assert_eq!(v["status"], "completed", "{:?}", v["reason"]);
    assert_misses_explained(&v);
    assert!(st.success());
    assert!(seen > 0 && sockets > 0, "shm {seen}, sockets {sockets}");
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
        v["status"],
        "completed",
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(v["frames"], 3000);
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
    assert_eq!(
        summary(&ls)["trajectory_digest"].as_str().unwrap(),
        reference
    );
}
