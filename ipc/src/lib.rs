//! The process set's transport: sample types, topic and service names, the per-run
//! iceoryx2 domain and the small API every process uses to open its ports. The only crate
//! of the workspace that knows iceoryx2.
//!
//! ```text
//! plant-proc --PlantState--> sensor-proc --Measurement--> controller-proc
//!     ^                                                        |
//!     +------Surfaces------- actuator-proc <------Command------+
//! ```
#![warn(missing_docs)]

pub mod clock;
pub mod layout;
mod ports;
pub mod run;
mod samples;
mod wake;

pub use ports::{Delivery, Endpoint, Pub, Sub, Topic, Wakeup, qos};
pub use run::{
    RunDomain, RunId, RunIdError, RunLock, Site, StaleReport, remove_stale_runs, stale_runs,
};
pub use samples::*;

/// The iceoryx2 release this build links, as iceoryx2 itself checks it between processes
/// ("0.10.0"): a run's processes must agree on it, and `hil --version` shows it.
pub fn iceoryx2_version() -> String {
    iceoryx2_bb_elementary::package_version::PackageVersion::get().to_string()
}

/// A transport failure: which operation, on what, and iceoryx2's own error (its `Debug`
/// form: iceoryx2's errors are many types, one per operation, and a peer can only act on
/// the operation and the name).
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// A node, service or path name iceoryx2 does not accept.
    #[error("iceoryx2: invalid {what} {name:?}: {detail}")]
    Name {
        /// Which kind of name.
        what: &'static str,
        /// The name.
        name: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// The process's node could not be created.
    #[error("iceoryx2: creating node {name}: {detail}")]
    Node {
        /// The node name.
        name: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A service (a topic or its event) could not be opened or created.
    #[error("iceoryx2: opening service {service}: {detail}")]
    Service {
        /// The service name.
        service: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    #[error("iceoryx2: {port} on {service}: {detail}")]
    Port {
        /// Which kind of port.
        port: &'static str,
        /// The service name.
        service: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
    /// Loaning, sending or notifying failed.
    #[error("iceoryx2: {op} on {service}: {detail}")]
    Send {
        /// `loan`, `send` or `notify`.
        op: &'static str,
        /// The service name.
        service: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
    /// Receiving or waiting failed.
    #[error("iceoryx2: {op} on {service}: {detail}")]
    Receive {
        /// `receive` or `wait`.
        op: &'static str,
        /// The service name.
        service: &'static str,
        /// iceoryx2's (or the system's) error.
        detail: String,
    },
    /// A file or directory of the run's domain could not be created, opened or locked.
    #[error("{what} {}: {source}", path.display())]
    Domain {
        /// `creating`, `opening`, `locking`.
        what: &'static str,
        /// The file.
        path: std::path::PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// The run's liveness lock is held by another launcher.
    #[error("run {run_id} is already locked by another launcher")]
    Locked {
        /// The run.
        run_id: run::RunId,
    },
}

pub(crate) fn detail(e: impl std::fmt::Debug) -> String {
    format!("{e:?}")
}

/// Quiet iceoryx2's own console logging (errors only); call first in `main`.
pub fn quiet_logging() {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
}
