//! Where `hil` finds the process binaries: beside itself (a build, or `cargo install --locked
//! --path hil`, which installs them all there), on `PATH`, or in `HIL_BIN_DIR`; and when
//! they are nowhere, an error that says where it looked. (`.ci/run` also runs a real
//! `cargo install --locked --path hil` into a temporary root and flies `hil run` from it.)

use hil_tests::*;
use std::path::Path;
use std::process::Command;

const SET: [&str; 5] = [
    "plant-proc",
    "sensor-proc",
    "controller-proc",
    "actuator-proc",
    "recorder",
];

fn copy(bins: &[&str], to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for b in bins {
        std::fs::copy(bin_dir().join(b), to.join(b)).unwrap();
    }
}

/// A short `hil run` of `hil` with this `PATH` and `HIL_BIN_DIR` (none: unset).
fn run_with(
    hil: &Path,
    path: &str,
    bin_dir: Option<&Path>,
    s: &Scratch,
    out: &str,
) -> std::process::Output {
    let mut c = Command::new(hil);
    c.args([
        "run",
        "--scenario",
        "case3",
        "--duration",
        "1",
        "--no-record",
    ])
    .args(["--out", out, "--ipc-base", &s.ipc_base()])
    .env("PATH", path);
    match bin_dir {
        Some(d) => c.env("HIL_BIN_DIR", d),
        None => c.env_remove("HIL_BIN_DIR"),
    };
    c.output().unwrap()
}

fn run_from(hil: &Path, path: &str, s: &Scratch, out: &str) -> std::process::Output {
    run_with(hil, path, None, s, out)
}

#[test]
fn binaries_are_found_beside_hil_then_on_path_and_missing_ones_are_named() {
    let _g = pipeline_lock();
    let s = Scratch::new("install");
    // The layout `cargo install --locked --path hil` makes: everything in one bin directory.
    let root = s.path.join("root/bin");
    copy(&["hil"], &root);
    copy(&SET, &root);
    let o = run_from(&root.join("hil"), "/usr/bin:/bin", &s, &s.join("beside"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(summary(&s.join("beside")).status, Status::Completed);

    // hil alone; the set in a directory on PATH.
    let alone = s.path.join("alone");
    copy(&["hil"], &alone);
    let on_path = s.path.join("on-path");
    copy(&SET, &on_path);
    let o = run_from(
        &alone.join("hil"),
        &format!("/usr/bin:{}:/bin", on_path.display()),
        &s,
        &s.join("path"),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // Nowhere complete: the error names each place and what it lacked.
    let partial = s.path.join("partial");
    copy(&SET[..2], &partial);
    let o = run_from(
        &alone.join("hil"),
        &format!("{}:/usr/bin", partial.display()),
        &s,
        &s.join("none"),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("cannot find the process binaries"), "{err}");
    assert!(
        err.contains(&format!("{} (beside hil: no plant-proc", alone.display())),
        "{err}"
    );
    assert!(
        err.contains(&format!(
            "{} (PATH: no controller-proc, actuator-proc, recorder)",
            partial.display()
        )),
        "{err}"
    );
    assert!(
        err.contains("cargo install --locked --path hil") && err.contains("HIL_BIN_DIR"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");

    // HIL_BIN_DIR, when set, is used.
    let o = run_with(
        &alone.join("hil"),
        "/usr/bin:/bin",
        Some(&on_path),
        &s,
        &s.join("env"),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
