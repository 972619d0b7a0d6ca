//! The controller on another host: the plant host's `hil run --controller remote` and the
//! controller host's `hil controller`, here on one machine with two iceoryx2 domains (the
//! controller host's is named apart) and the link over TCP on 127.0.0.1.

use hil_tests::*;
use std::process::{Child, Stdio};
use std::time::Duration;

/// A free TCP port on loopback (the OS picks one; released before use).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// The plant host: `hil run --controller remote` in the background.
fn plant(s: &Scratch, out: &str, link: &str, args: &[&str]) -> Child {
    hil()
        .args([
            "run",
            "--controller",
            "remote",
            "--link",
            link,
            "--no-record",
        ])
        .args(["--out", out, "--ipc-base", &s.ipc_base()])
        .args(args)
        .stdout(Stdio::null())
        .spawn()
        .expect("start hil run")
}

/// The controller host: `hil controller` in the background, stderr kept.
fn far(s: &Scratch, out: &str, link: &str, args: &[&str]) -> Child {
    hil()
        .args(["controller", "--link", link, "--out", out])
        .args(["--ipc-base", &s.ipc_base()])
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start hil controller")
}

fn stderr_of(c: Child) -> (std::process::ExitStatus, String) {
    let o = c.wait_with_output().expect("wait");
    (o.status, String::from_utf8_lossy(&o.stderr).into_owned())
}

/// Nothing of either domain of run `id` is left in /dev/shm.
fn both_sides_clean(v: &RunSummary) {
    assert_clean(v);
    let far = shm_files(format!("r{}", v.run_id));
    assert!(far.is_empty(), "controller host left {far:?}");
}

fn link(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

#[test]
fn lockstep_across_the_link_gives_the_local_digest() {
    let _g = pipeline_lock();
    let s = Scratch::new("rls");
    let local = sim_digest(&s, "case1");
    let ep = link(free_port());
    let out = s.join("p");
    let mut p = plant(&s, &out, &ep, &["--scenario", "case1"]);
    let c = far(&s, &s.join("c"), &ep, &[]);
    let (st, _) = wait_exit(&mut p, Duration::from_secs(120));
    let (cs, err) = stderr_of(c);
    assert!(
        st.success() && cs.success(),
        "plant {st:?}, controller host {cs:?}: {err}"
    );
    let v = summary(&out);
    assert_eq!(v.trajectory_digest, local, "the same flight as hil sim");
    assert_eq!(v.flight.controller.kind, scenario::ControllerSlot::Remote);
    assert!(
        v.flight
            .controller
            .name
            .as_deref()
            .is_some_and(|n| n.starts_with("remote: "))
    );
    let l = v.link.as_ref().expect("link summary");
    // Down: the 1 500 controller frames' measurements (the others would cross for
    // nothing), the FINAL one, START and STOP; up: 1 500 commands and the FINAL one.
    assert_eq!((l.sent, l.received, l.gaps), (1_503, 1_501, 0), "{l:?}");
    for m in [
        "link_rtt",
        "link_network",
        "hop_link_controller",
        "hop_controller_link",
        "compute_controller",
        "hop_sensor_link",
        "hop_link_actuator",
    ] {
        assert_eq!(latency_count(&v, m), 1500, "{m}");
    }
    assert_eq!(latency_count(&v, "hop_sensor_controller"), 0);
    assert_accounted(&v, &[("link_rtt", 1500), ("compute_controller", 1500)]);
    both_sides_clean(&v);
}

#[test]
fn real_time_across_the_link_measures_the_round_trip_and_explains_every_miss() {
    let _g = pipeline_lock();
    let s = Scratch::new("rrt");
    let ep = link(free_port());
    let out = s.join("p");
    let args = [
        "--scenario",
        "case1",
        "--mode",
        "realtime",
        "--duration",
        "5",
        "--max-misses",
        "5000",
    ];
    let mut p = plant(&s, &out, &ep, &args);
    let c = far(&s, &s.join("c"), &ep, &[]);
    let (_, _) = wait_exit(&mut p, Duration::from_secs(60));
    let (cs, err) = stderr_of(c);
    assert!(cs.success(), "controller host {cs:?}: {err}");
    let v = summary(&out);
    assert_eq!(v.status, Status::Completed, "{:?}", v.reason);
    assert_eq!(v.frames, 5000);
    assert_misses_explained(&v);
    // One round trip per controller frame, or a reason it has none (a measurement the
    // link skipped under load, a command that never came back).
    assert_accounted(
        &v,
        &[
            ("link_rtt", 500),
            ("compute_controller", 500),
            ("hop_link_actuator", 500),
            ("turnaround", 5000),
        ],
    );
    let rtt = &v.latency_ns["link_rtt"];
    assert!(rtt.p50 > 0 && rtt.p50 <= rtt.p99, "{rtt:?}");
    assert!(v.latency_ns["link_network"].p50 <= rtt.p50);
    both_sides_clean(&v);
}

/// A lockstep run long enough that a kill always lands mid-run.
fn long_run(s: &Scratch, ep: &str) -> (Child, Child, String) {
    let out = s.join("p");
    let mut p = plant(s, &out, ep, &["--scenario", "case1", "--duration", "3600"]);
    let c = far(s, &s.join("c"), ep, &[]);
    wait_until_flying(&mut p, &out);
    std::thread::sleep(Duration::from_millis(300));
    (p, c, out)
}

#[test]
fn the_far_controller_killed_ends_both_sides_naming_the_link() {
    let _g = pipeline_lock();
    let s = Scratch::new("rk1");
    let ep = link(free_port());
    let (mut p, c, out) = long_run(&s, &ep);
    let far_out = s.join("c");
    let pid = find_process("controller-proc", &far_out).expect("the far controller");
    // SAFETY: signalling a child of this test by pid.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let (st, _) = wait_exit(&mut p, Duration::from_secs(30));
    let (cs, err) = stderr_of(c);
    assert!(!st.success() && !cs.success());
    assert!(err.contains("controller-proc killed by SIGKILL"), "{err}");
    let v = summary(&out);
    assert_eq!(v.status, Status::Aborted);
    let reason = v.reason.as_deref().unwrap();
    assert!(
        reason.contains("link-proc") && reason.contains("controller host"),
        "{reason}"
    );
    both_sides_clean(&v);
}

#[test]
fn the_link_cut_ends_both_sides() {
    let _g = pipeline_lock();
    let s = Scratch::new("rk2");
    let ep = link(free_port());
    let (mut p, c, out) = long_run(&s, &ep);
    let pid = find_process("link-proc", &out).expect("the plant host's link");
    // SAFETY: as above.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let (st, _) = wait_exit(&mut p, Duration::from_secs(30));
    let (cs, err) = stderr_of(c);
    assert!(!st.success() && !cs.success());
    assert!(err.contains("the plant host's link left"), "{err}");
    let v = summary(&out);
    let reason = v.reason.as_deref().unwrap();
    assert!(reason.contains("link-proc killed by SIGKILL"), "{reason}");
    both_sides_clean(&v);
}

#[test]
fn nobody_at_either_end_is_bad_input() {
    let _g = pipeline_lock();
    let s = Scratch::new("rno");
    let ep = link(free_port());
    let out = s.join("p");
    let o = run_hil(&[
        "run",
        "--controller",
        "remote",
        "--link",
        &ep,
        "--attach-timeout",
        "2",
        "--no-record",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let v = summary(&out);
    assert!(
        v.reason
            .as_deref()
            .unwrap()
            .contains("no controller host connected"),
        "{:?}",
        v.reason
    );
    assert_clean(&v);
    let o = run_hil(&[
        "controller",
        "--link",
        &ep,
        "--connect-timeout",
        "2",
        "--out",
        &s.join("c"),
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("nobody answered at tcp/127.0.0.1"), "{err}");
}

#[test]
fn a_controller_host_with_another_scenario_refuses_naming_the_field() {
    let _g = pipeline_lock();
    let s = Scratch::new("rsc");
    let ep = link(free_port());
    let out = s.join("p");
    let mut p = plant(
        &s,
        &out,
        &ep,
        &["--scenario", "case1", "--attach-timeout", "4"],
    );
    let o = run_hil(&[
        "controller",
        "--link",
        &ep,
        "--scenario",
        "case2",
        "--out",
        &s.join("c"),
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("differs") && err.contains("controller.k1"),
        "{err}"
    );
    let (st, _) = wait_exit(&mut p, Duration::from_secs(30));
    assert_eq!(st.code(), Some(2), "the plant host waited for nobody");
    // The same scenario is accepted (its pipeline, here remote, is the plant host's).
    let mut p = plant(&s, &out, &ep, &["--scenario", "case3", "--duration", "1"]);
    let c = far(&s, &s.join("c2"), &ep, &["--scenario", "case3"]);
    let (st, _) = wait_exit(&mut p, Duration::from_secs(60));
    let (cs, err) = stderr_of(c);
    assert!(st.success() && cs.success(), "{err}");
}

#[test]
fn listening_beyond_loopback_needs_an_explicit_option() {
    let s = Scratch::new("rex");
    let o = run_hil(&[
        "run",
        "--controller",
        "remote",
        "--link",
        "tcp/0.0.0.0:7447",
        "--out",
        &s.join("p"),
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("pipeline.link.endpoint") && err.contains("--link-expose"),
        "{err}"
    );
}

/// A CA and a certificate for 127.0.0.1 signed by it, with openssl.
fn pki(dir: &std::path::Path, name: &str) -> (String, String, String) {
    let p = |f: &str| dir.join(format!("{name}-{f}")).display().to_string();
    let sh = format!(
        "set -e; cd {d}
         openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN={name}-ca -keyout {ca_key} -out {ca} 2>/dev/null
         openssl req -newkey rsa:2048 -nodes -subj /CN=127.0.0.1 -keyout {key} -out {csr} 2>/dev/null
         printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\\n' > {ext}
         openssl x509 -req -in {csr} -CA {ca} -CAkey {ca_key} -CAcreateserial -days 2 -extfile {ext} -out {cert} 2>/dev/null",
        d = dir.display(),
        ca_key = p("ca.key"),
        ca = p("ca.pem"),
        key = p("key.pem"),
        csr = p("req.csr"),
        ext = p("ext.cnf"),
        cert = p("cert.pem"),
    );
    let st = std::process::Command::new("sh")
        .args(["-c", &sh])
        .status()
        .expect("openssl");
    assert!(st.success(), "openssl failed");
    (p("ca.pem"), p("cert.pem"), p("key.pem"))
}

/// With the plant host's `tls` options: a controller host with `refused` options never
/// joins (exit 2 on both sides), one with `flies` does. The flown run's summary.
fn refused_then_flies(s: &Scratch, tls: &[&str], refused: &[&str], flies: &[&str]) -> RunSummary {
    let ep = link(free_port());
    let out = s.join("p");
    let mut args = vec![
        "--scenario",
        "case3",
        "--duration",
        "1",
        "--attach-timeout",
        "4",
    ];
    args.extend(tls);
    let mut p = plant(s, &out, &ep, &args);
    let mut far_args = vec!["controller", "--link", &ep, "--connect-timeout", "2"];
    let c0 = s.join("c0");
    let base = s.ipc_base();
    far_args.extend(["--out", &c0, "--ipc-base", &base]);
    far_args.extend(refused);
    let o = run_hil(&far_args);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let (st, _) = wait_exit(&mut p, Duration::from_secs(30));
    assert_eq!(st.code(), Some(2), "the plant host waited for nobody");
    let mut p = plant(s, &out, &ep, &args);
    let c = far(s, &s.join("c1"), &ep, flies);
    let (st, _) = wait_exit(&mut p, Duration::from_secs(60));
    let (cs, err) = stderr_of(c);
    assert!(st.success() && cs.success(), "{err}");
    let v = summary(&out);
    both_sides_clean(&v);
    v
}

#[test]
fn tls_flies_with_the_right_ca_and_refuses_another() {
    let _g = pipeline_lock();
    let s = Scratch::new("rtl");
    let (ca, cert, key) = pki(&s.path, "a");
    let (other_ca, _, _) = pki(&s.path, "b");
    let tls = ["--link-cert", cert.as_str(), "--link-key", key.as_str()];
    // Another CA: the controller host cannot verify the plant host and never joins.
    let v = refused_then_flies(&s, &tls, &["--tls-ca", &other_ca], &["--tls-ca", &ca]);
    assert!(
        v.link
            .as_ref()
            .is_some_and(|l| l.tls && l.endpoint.starts_with("tls/"))
    );
}

#[test]
fn mutual_tls_admits_only_a_controller_host_with_a_client_certificate() {
    let _g = pipeline_lock();
    let s = Scratch::new("rmt");
    let (ca, cert, key) = pki(&s.path, "m");
    let tls = [
        "--link-cert",
        cert.as_str(),
        "--link-key",
        key.as_str(),
        "--link-client-ca",
        ca.as_str(),
    ];
    let client = [
        "--tls-ca",
        ca.as_str(),
        "--tls-cert",
        cert.as_str(),
        "--tls-key",
        key.as_str(),
    ];
    refused_then_flies(&s, &tls, &["--tls-ca", &ca], &client);
}

#[test]
fn without_the_link_binary_local_runs_fly_and_remote_ones_say_how_to_build_it() {
    let _g = pipeline_lock();
    let s = Scratch::new("rnb");
    // The binaries of a plain `cargo build --release`: everything but link-proc.
    let bins = s.path.join("bin");
    std::fs::create_dir_all(&bins).unwrap();
    for b in [
        "plant-proc",
        "sensor-proc",
        "controller-proc",
        "actuator-proc",
        "recorder",
    ] {
        std::os::unix::fs::symlink(bin_dir().join(b), bins.join(b)).unwrap();
    }
    let run = |args: &[&str]| hil().env("HIL_BIN_DIR", &bins).args(args).output().unwrap();
    let base = s.ipc_base();
    let o = run(&[
        "run",
        "--scenario",
        "case3",
        "--duration",
        "1",
        "--no-record",
        "--out",
        &s.join("l"),
        "--ipc-base",
        &base,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&[
        "run",
        "--controller",
        "remote",
        "--no-record",
        "--out",
        &s.join("r"),
        "--ipc-base",
        &base,
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cannot find link-proc") && err.contains("-p link-proc"),
        "{err}"
    );
}
