//! The `link-proc` binary's own argument handling, and a hello that finds nobody.

use std::process::Command;

#[test]
fn rejects_bad_arguments_with_exit_code_2() {
    runtime::testing::rejects_bad_arguments(env!("CARGO_BIN_EXE_link-proc"), "link");
}

#[test]
fn a_hello_to_nobody_and_a_bad_endpoint_exit_2_with_one_line() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port");
    let dir = std::env::temp_dir().join(format!("hil-link-hello-{}", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_link-proc"))
        .args(["hello", "--connect", &format!("tcp/127.0.0.1:{port}")])
        .arg("--out")
        .arg(&dir)
        .args(["--timeout", "1"])
        .output()
        .expect("run link-proc hello");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("nobody answered"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let o = Command::new(env!("CARGO_BIN_EXE_link-proc"))
        .args(["hello", "--connect", "udp/1.2.3.4:5", "--out"])
        .arg(&dir)
        .output()
        .expect("run link-proc hello");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("tcp/HOST:PORT"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
