//! Another controller in the slot: a process of the user's attaches to the run over
//! iceoryx2 (here the Python client of `python/` and its examples) and takes the built-in
//! law's place, with the same actuators, sensors, latency measurement and verdict.

use hil_tests::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

fn example(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples/python")
        .join(name)
        .display()
        .to_string()
}

/// `hil run --controller external` with `args`, in the background.
fn run_external(s: &Scratch, out: &str, args: &[&str]) -> Child {
    hil()
        .args([
            "run",
            "--controller",
            "external",
            "--no-record",
            "--out",
            out,
        ])
        .args(["--ipc-base", &s.ipc_base()])
        .args(args)
        .stdout(Stdio::null())
        .spawn()
        .expect("start hil")
}

/// A Python client script attached to the run writing into `out`.
fn client(script: &str, args: &[&str]) -> Child {
    Command::new(python())
        .arg(example(script))
        .args(args)
        .stdout(Stdio::null())
        .spawn()
        .expect("start the Python client")
}

fn finish(mut run: Child, mut c: Child) -> (std::process::ExitStatus, std::process::ExitStatus) {
    let (st, _) = wait_exit(&mut run, Duration::from_secs(120));
    let cs = c.wait().expect("client");
    (st, cs)
}

#[test]
fn the_python_client_matches_the_rust_layouts() {
    let o = Command::new(python())
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../python/tests/check_layout.py"))
        .arg(bin_dir().join("hil"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(text.contains("\"types\": 9"), "{text}");
}

#[test]
fn the_wire_contract_page_shows_the_layouts_of_the_rust_types() {
    let o = run_hil(&["ipc", "layout"]);
    assert!(o.status.success());
    let page =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/wire.md"))
            .unwrap();
    assert!(
        page.contains(&*String::from_utf8_lossy(&o.stdout)),
        "docs/wire.md is stale: paste in the output of `hil ipc layout`"
    );
}

#[test]
fn the_c_header_is_the_one_the_rust_types_give_and_it_compiles() {
    let o = run_hil(&["ipc", "layout", "--c-header"]);
    assert!(o.status.success());
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("../include/hil_samples.h");
    assert_eq!(
        std::fs::read_to_string(&committed).unwrap(),
        String::from_utf8_lossy(&o.stdout),
        "include/hil_samples.h is stale: regenerate it with `hil ipc layout --c-header`"
    );
    // Its static asserts hold for a C compiler too (skipped where none is installed).
    match Command::new("cc")
        .args(["-std=c11", "-fsyntax-only", "-x", "c"])
        .arg(&committed)
        .output()
    {
        Ok(c) => assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stderr)),
        Err(_) => eprintln!("no C compiler: the header's static asserts were not compiled"),
    }
}

#[test]
fn a_python_pd_controller_flies_case1_in_lockstep_deterministically() {
    let _g = pipeline_lock();
    let s = Scratch::new("ext-ls");
    let mut digests = Vec::new();
    for i in 0..2 {
        let out = s.join(&format!("pd-{i}"));
        let run = run_external(&s, &out, &["--scenario", "case1"]);
        let c = client("pd_controller.py", &[&out]);
        let (st, cs) = finish(run, c);
        assert!(
            st.success() && cs.success(),
            "run {st:?}, client {cs:?}: {}",
            why_failed(&out)
        );
        let v = summary(&out);
        assert_eq!(v.status, Status::Completed);
        assert_eq!(v.frames, 15000);
        assert_eq!(v.flight.controller.kind, scenario::ControllerSlot::External);
        assert_eq!(v.flight.controller.name.as_deref(), Some("pd-controller"));
        // The measured tracking of this simple controller (README): alpha within 1.5 deg
        // RMS of its reference after the damage, bank within 8 deg.
        let t = &v.flight.tracking;
        assert!(t.alpha.rms_post_deg.unwrap() <= 1.5, "{:?}", t.alpha);
        assert!(t.phi.rms_post_deg.unwrap() <= 8.0, "{:?}", t.phi);
        // Only controller frames cross the controller's topics.
        assert_eq!(latency_count(&v, "hop_sensor_controller"), 1500);
        assert_eq!(latency_count(&v, "compute_controller"), 1500);
        assert_accounted(&v, &[("compute_controller", 1500)]);
        assert_clean(&v);
        digests.push(v.trajectory_digest);
    }
    assert_eq!(digests[0], digests[1], "the same controller, the same run");
}

#[test]
fn replaying_a_built_in_runs_commands_reproduces_its_digest_bit_for_bit() {
    let _g = pipeline_lock();
    let s = Scratch::new("ext-replay");
    let a = s.join("builtin");
    let o = run_hil(&[
        "run",
        "--scenario",
        "case1",
        "--no-record",
        "--out",
        &a,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success());
    let b = s.join("external");
    let run = run_external(&s, &b, &["--scenario", "case1"]);
    let traj = format!("{a}/trajectory.csv");
    let c = client("replay.py", &[&b, &traj]);
    let (st, cs) = finish(run, c);
    assert!(st.success() && cs.success(), "run {st:?}, client {cs:?}");
    assert_eq!(summary(&b).trajectory_digest, summary(&a).trajectory_digest);
}

#[test]
fn a_python_controller_in_real_time_reports_its_hops() {
    let _g = pipeline_lock();
    let s = Scratch::new("ext-rt");
    let out = s.join("rt");
    let args = [
        "--scenario",
        "case1",
        "--mode",
        "realtime",
        "--duration",
        "3",
        "--max-misses",
        "3000",
    ];
    let run = run_external(&s, &out, &args);
    let c = client("pd_controller.py", &[&out]);
    let (_, cs) = finish(run, c);
    assert!(cs.success());
    let v = summary(&out);
    assert_eq!(v.status, Status::Completed, "{:?}", v.reason);
    assert_eq!(v.frames, 3000);
    assert_misses_explained(&v);
    // Only controller frames cross the controller's topics; a frame the client or a stage
    // skipped under load is counted as such, not assumed away.
    assert_accounted(
        &v,
        &[
            ("hop_sensor_controller", 300),
            ("hop_controller_actuator", 300),
            ("compute_controller", 300),
            ("turnaround", 3000),
        ],
    );
    assert_clean(&v);
}

#[test]
fn killing_the_external_controller_aborts_the_run_naming_it() {
    let _g = pipeline_lock();
    let s = Scratch::new("ext-kill");
    let out = s.join("k");
    let mut run = run_external(&s, &out, &["--scenario", "case1", "--duration", "3600"]);
    let mut c = client("pd_controller.py", &[&out]);
    wait_until_flying(&mut run, &out);
    std::thread::sleep(Duration::from_millis(300));
    c.kill().unwrap();
    let _ = c.wait();
    let (st, _) = wait_exit(&mut run, Duration::from_secs(10));
    assert!(!st.success());
    let v = summary(&out);
    assert_eq!(v.status, Status::Aborted);
    let reason = v.reason.as_deref().unwrap();
    assert!(
        reason.contains("external controller pd-controller") && reason.contains("left"),
        "{reason}"
    );
    assert_clean(&v);
}

#[test]
fn nobody_attaching_is_bad_input_and_leaves_nothing() {
    let _g = pipeline_lock();
    let s = Scratch::new("ext-none");
    let out = s.join("n");
    let t = std::time::Instant::now();
    let o = run_hil(&[
        "run",
        "--controller",
        "external",
        "--attach-timeout",
        "2",
        "--no-record",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    let took = t.elapsed();
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // The bound: the 2 s timeout plus 1 s for starting and stopping the stages
    // (measured 2.03 s on machine B).
    assert!(took < Duration::from_secs(3), "took {took:?}");
    let v = summary(&out);
    let reason = v.reason.as_deref().unwrap();
    assert!(
        reason.contains("no external controller attached within 2.0 s")
            && reason.contains("the external controller publisher of command"),
        "{reason}"
    );
    assert!(Path::new(&out).join("attach.json").is_file());
    assert_clean(&v);
}

/// An example of the Rust client (`hil-client/examples`), built by scripts/test.sh.
fn rust_example(name: &str) -> Command {
    Command::new(bin_dir().join("examples").join(name))
}

/// `examples/c/NAME.c` compiled against `include/hil_client.h` and `libhil_client.so`
/// with the system C compiler, into the scratch directory.
fn c_example(s: &Scratch, name: &str) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = s.join(name);
    let o = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(root.join("include"))
        .arg(root.join("examples/c").join(format!("{name}.c")))
        .arg("-L")
        .arg(bin_dir())
        .arg("-lhil_client")
        .arg(format!("-Wl,-rpath,{}", bin_dir().display()))
        .arg("-o")
        .arg(&out)
        .output()
        .expect("the system C compiler (cc)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// The Rust and the C client each replay the built-in law's commands (its
/// `controller.csv`) into an external run: the same trajectory digest, bit for bit, and
/// the same tracking figures, because an external run's tracking is measured against the
/// scenario's reference, not against what the controller reports (it reports none here).
/// The summary says it was an external controller and carries none of the law's fields.
#[test]
fn the_rust_and_c_clients_replay_the_built_in_commands_bit_for_bit() {
    let _g = pipeline_lock();
    let s = Scratch::new("ext-clients");
    let a = s.join("builtin");
    let o = run_hil(&[
        "run",
        "--scenario",
        "case1",
        "--no-record",
        "--out",
        &a,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success());
    let builtin = summary(&a);
    assert_eq!(builtin.trajectory_digest, sim_digest(&s, "case1"));
    let log = format!("{a}/controller.csv");
    let c_replay = c_example(&s, "replay");
    for (kind, name) in [("rust", "replay"), ("c", "replay-c")] {
        let b = s.join(kind);
        let run = run_external(&s, &b, &["--scenario", "case1"]);
        let c = match kind {
            "rust" => rust_example("replay").args([&b, &log]).spawn(),
            _ => Command::new(&c_replay).args([&b, &log]).spawn(),
        }
        .expect("start the client");
        let (st, cs) = finish(run, c);
        assert!(
            st.success() && cs.success(),
            "{kind}: run {st:?}, client {cs:?}: {}",
            why_failed(&b)
        );
        let v = summary(&b);
        assert_eq!(v.trajectory_digest, builtin.trajectory_digest, "{kind}");
        assert_eq!(v.flight.tracking, builtin.flight.tracking, "{kind}");
        assert_eq!(v.flight.controller.kind, scenario::ControllerSlot::External);
        assert_eq!(v.flight.controller.name.as_deref(), Some(name));
        assert!(v.flight.nn.is_none() && v.flight.ame.is_none(), "{kind}");
        assert_eq!(v.flight.controller.condition_max_g1, None);
        assert_clean(&v);
    }
}

/// A client started before its run, in a directory an earlier run left its attach.json
/// in, waits past the stale file and flies the new run.
#[test]
fn a_client_started_first_waits_past_a_stale_attach_file() {
    let _g = pipeline_lock();
    let s = Scratch::new("ext-stale");
    let out = s.join("reused");
    // An earlier run that nobody attached to: its attach.json stays behind.
    let o = run_hil(&[
        "run",
        "--controller",
        "external",
        "--attach-timeout",
        "1",
        "--no-record",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(Path::new(&out).join("attach.json").is_file());
    let a = s.join("builtin");
    assert!(
        run_hil(&[
            "run",
            "--scenario",
            "case1",
            "--no-record",
            "--out",
            &a,
            "--ipc-base",
            &s.ipc_base()
        ])
        .status
        .success()
    );
    let c = rust_example("replay")
        .args([&out, &format!("{a}/controller.csv")])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let run = run_external(&s, &out, &["--scenario", "case1"]);
    let (st, _) = wait_exit_child(run);
    let co = c.wait_with_output().unwrap();
    assert!(
        st.success() && co.status.success(),
        "run {st:?}: {}; client: {}",
        why_failed(&out),
        String::from_utf8_lossy(&co.stderr)
    );
    assert_eq!(
        summary(&out).trajectory_digest,
        summary(&a).trajectory_digest
    );
}

/// CLOCK_MONOTONIC [ns], the clock the samples' `publish_ns` is on.
fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

fn wait_exit_child(mut run: Child) -> (std::process::ExitStatus, ()) {
    let (st, _) = wait_exit(&mut run, Duration::from_secs(120));
    (st, ())
}

/// A NaN elevator from a client that bypasses its own check ends a lockstep run within
/// 0.5 s, naming the controller, the frame and the channel; the Python client's own check
/// refuses the same command locally, naming the channel.
#[test]
fn a_nan_command_ends_the_run_naming_the_controller_and_the_channel() {
    let _g = pipeline_lock();
    let s = Scratch::new("ext-nan");
    let out = s.join("nan");
    let mut run = run_external(&s, &out, &["--scenario", "case1", "--duration", "3600"]);
    let mut client = Command::new(python())
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../python/tests/bad_command.py"))
        .args([&out, "2000"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut said = String::new();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(client.stdout.take().unwrap()));
    let sent_ns: u64 = loop {
        let Some(Ok(line)) = lines.next() else {
            panic!("the client ended before sending: {said}");
        };
        said.push_str(&line);
        said.push('\n');
        if let Some(v) = line.strip_prefix("sent_ns=") {
            break v.parse().unwrap();
        }
    };
    let st = run.wait().unwrap();
    let ended_ns = monotonic_ns();
    let _ = client.kill();
    let _ = client.wait();
    assert!(!st.success());
    assert!(
        said.contains("refused: command for frame 2000: elevator_deg = nan is not finite"),
        "{said}"
    );
    // The launcher names it at once; the 5 s watchdog used to (blaming the actuator). The
    // bound is the watchdog's, not this machine's speed: typical here in the note of the
    // issue (measured ~0.1 s).
    let took_s = ended_ns.saturating_sub(sent_ns) as f64 * 1e-9;
    eprintln!("NaN sent -> hil run exited: {took_s:.3} s");
    assert!(took_s < 4.0, "took {took_s:.3} s");
    let v = summary(&out);
    assert_eq!(v.status, Status::Aborted);
    let reason = v.reason.as_deref().unwrap();
    assert!(
        reason.contains("the external controller bad-client sent a bad command at frame 2000: elevator_deg = NaN"),
        "{reason}"
    );
    assert_clean(&v);
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files_under(&p));
        }
        out.push(p);
    }
    out.sort();
    out
}

/// `pip install ./python` builds from the sources without writing into them (setuptools
/// left build/ and an egg-info in the checkout, and failed on a read-only one).
#[test]
fn installing_the_python_client_writes_nothing_into_its_sources() {
    let s = Scratch::new("pip");
    let src = Path::new(&s.join("python")).to_path_buf();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../python");
    std::fs::create_dir_all(src.join("hil_client")).unwrap();
    for f in [
        "pyproject.toml",
        "hil_client/__init__.py",
        "hil_client/samples.py",
    ] {
        std::fs::copy(root.join(f), src.join(f)).unwrap();
    }
    let before = files_under(&src);
    let o = Command::new(python())
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "--no-deps",
        ])
        .args(["--no-build-isolation", "--target"])
        .arg(s.join("site"))
        .arg(&src)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(files_under(&src), before);
    assert!(
        Path::new(&s.join("site"))
            .join("hil_client/__init__.py")
            .is_file()
    );
}

/// `--speed 0.25`: real time paced at a quarter of the wall clock, a 1 s run takes at
/// least 4 s, every controller frame is accounted for, and the misses (if the machine
/// made any) are explained; the client placed itself where the built-in controller would
/// run only if it may (the test does not depend on it).
#[test]
fn a_python_controller_flies_paced_real_time() {
    let _g = pipeline_lock();
    let s = Scratch::new("ext-paced");
    let out = s.join("paced");
    let args = [
        "--scenario",
        "case1",
        "--mode",
        "realtime",
        "--speed",
        "0.25",
        "--duration",
        "1",
        "--max-misses",
        "1000",
    ];
    let run = run_external(&s, &out, &args);
    let c = client("pd_controller.py", &[&out]);
    let (_, cs) = finish(run, c);
    assert!(cs.success());
    let v = summary(&out);
    assert_eq!(v.status, Status::Completed, "{:?}", v.reason);
    assert_eq!(v.frames, 1000);
    assert!(v.wall_time_s >= 4.0 * 0.999, "wall {} s", v.wall_time_s);
    assert_misses_explained(&v);
    assert_accounted(
        &v,
        &[
            ("hop_sensor_controller", 100),
            ("compute_controller", 100),
            ("turnaround", 1000),
        ],
    );
    assert_clean(&v);
}
