//! Another controller in the slot: a process of the user's attaches to the run over
//! iceoryx2 (here the Python client of `python/` and its examples) and takes the built-in
//! law's place, with the same actuators, sensors, latency measurement and verdict.

use hil_tests::*;
use std::path::Path;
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
