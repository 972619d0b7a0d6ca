//! Checks every process binary must pass, shared by their integration tests (which also
//! make `cargo test` build the binaries the launcher starts).

use std::process::Command;

/// A process binary given a configuration that does not exist, or a malformed run id,
/// exits with code 2 and one error line naming the problem, and leaves a report saying so.
pub fn rejects_bad_arguments(binary: &str, name: &str) {
    let dir = std::env::temp_dir().join(format!("hil-proc-args-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let missing = dir.join("missing.toml");
    let args =
        crate::ProcessArgs::new(missing, ipc::RunId::new(0xab), dir.clone(), dir.join("ipc"));
    let out = Command::new(binary)
        .args(args.to_args())
        .output()
        .expect("run the process binary");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{binary}: {err}");
    assert!(
        err.contains("missing.toml") && err.contains("cannot read"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let report = std::fs::read_to_string(dir.join("proc").join(format!("{name}.json")))
        .expect("report written");
    assert!(
        report.contains("\"failed\"") && report.contains("missing.toml"),
        "{report}"
    );

    let out = Command::new(binary)
        .args(["--config", "x.toml", "--run-id", "not-hex", "--out"])
        .arg(&dir)
        .output()
        .expect("run the process binary");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--run-id"));
    let _ = std::fs::remove_dir_all(&dir);
}
