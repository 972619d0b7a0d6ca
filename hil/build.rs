//! What `hil --version` compares the build with: the versions of iceoryx2 and rerun in the
//! checkout's `Cargo.lock` (what the tests ran with), and the compiler. `cargo install`
//! without `--locked` resolves the dependencies afresh and ignores that file, so a build
//! can differ from it; the binary then says so.

use std::path::Path;

fn main() {
    let dir = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default();
    let lock_path = Path::new(&dir).join("..").join("Cargo.lock");
    println!("cargo:rerun-if-changed={}", lock_path.display());
    let lock = std::fs::read_to_string(&lock_path).unwrap_or_default();
    for (krate, var) in [
        ("iceoryx2", "HIL_LOCK_ICEORYX2"),
        ("rerun", "HIL_LOCK_RERUN"),
    ] {
        println!("cargo:rustc-env={var}={}", locked_version(&lock, krate));
    }
    // rerun is pinned exactly in the workspace manifest, so the pin is what every build
    // links (asking the rerun crate itself would link the SDK into `hil`: +2.8 MB).
    let manifest_path = Path::new(&dir).join("..").join("Cargo.toml");
    println!("cargo:rerun-if-changed={}", manifest_path.display());
    let manifest = std::fs::read_to_string(&manifest_path).unwrap_or_default();
    let pin = manifest
        .lines()
        .find(|l| l.trim_start().starts_with("rerun = "))
        .and_then(|l| l.split("version = \"=").nth(1))
        .and_then(|v| v.split('"').next())
        .unwrap_or("unknown");
    println!("cargo:rustc-env=HIL_RERUN_PIN={pin}");
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = std::process::Command::new(rustc)
        .arg("--version")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .and_then(|v| v.split_whitespace().nth(1).map(str::to_string))
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=HIL_RUSTC_VERSION={version}");
}

/// The version of package `name` in a `Cargo.lock` ("unknown" without one).
fn locked_version(lock: &str, name: &str) -> String {
    let wanted = format!("name = \"{name}\"");
    let mut lines = lock.lines();
    while let Some(line) = lines.next() {
        if line.trim() == wanted
            && let Some(v) = lines
                .next()
                .and_then(|l| l.trim().strip_prefix("version = "))
        {
            return v.trim_matches('"').to_string();
        }
    }
    "unknown".into()
}
