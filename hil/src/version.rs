//! `hil --version`: what this build links, beside what the checkout's `Cargo.lock` (the
//! versions the tests ran with) says. `cargo install` without `--locked` ignores that file
//! and resolves every dependency afresh, so an install can link versions no test here ran.

/// The versions of one build.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Versions {
    /// iceoryx2, as linked (its own version check between processes).
    pub iceoryx2: String,
    /// The rerun SDK, as linked: the exact version the workspace pins (`=x.y.z`).
    pub rerun: String,
    /// The compiler that built it.
    pub rustc: String,
    /// iceoryx2 in the checkout's `Cargo.lock` ("unknown" without one).
    pub lock_iceoryx2: &'static str,
    /// rerun in the checkout's `Cargo.lock`.
    pub lock_rerun: &'static str,
}

impl Versions {
    /// This build's.
    pub fn of_build() -> Self {
        Self {
            iceoryx2: ipc::iceoryx2_version(),
            rerun: env!("HIL_RERUN_PIN").to_string(),
            rustc: env!("HIL_RUSTC_VERSION").to_string(),
            lock_iceoryx2: env!("HIL_LOCK_ICEORYX2"),
            lock_rerun: env!("HIL_LOCK_RERUN"),
        }
    }

    /// Whether the linked iceoryx2 and rerun are those of `Cargo.lock`.
    pub fn match_lock(&self) -> bool {
        self.iceoryx2 == self.lock_iceoryx2 && self.rerun == self.lock_rerun
    }

    /// "iceoryx2 0.10.0, rerun 0.36.3, rustc 1.95.0; as in Cargo.lock", or what differs
    /// and how to reinstall.
    pub fn describe(&self) -> String {
        let linked = format!(
            "iceoryx2 {}, rerun {}, rustc {}",
            self.iceoryx2, self.rerun, self.rustc
        );
        if self.match_lock() {
            format!("{linked}; as in Cargo.lock")
        } else {
            format!(
                "{linked}; Cargo.lock has iceoryx2 {}, rerun {}: built without --locked? \
                 reinstall with `cargo install --locked --path hil`",
                self.lock_iceoryx2, self.lock_rerun
            )
        }
    }
}

/// The `--version` text: "0.1.0 (iceoryx2 0.10.0, rerun 0.36.3, rustc 1.95.0; as in
/// Cargo.lock)".
pub fn line() -> String {
    format!(
        "{} ({})",
        env!("CARGO_PKG_VERSION"),
        Versions::of_build().describe()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tests run with the checkout's lock: the build links what it pins.
    #[test]
    fn a_locked_build_links_the_versions_of_cargo_lock() {
        let v = Versions::of_build();
        assert_eq!(v.iceoryx2, v.lock_iceoryx2, "{v:?}");
        assert_eq!(v.rerun, v.lock_rerun, "{v:?}");
        assert!(
            v.describe().ends_with("as in Cargo.lock"),
            "{}",
            v.describe()
        );
        let drifted = Versions {
            iceoryx2: "0.10.9".into(),
            ..v
        };
        assert!(drifted.describe().contains("cargo install --locked"));
    }
}
