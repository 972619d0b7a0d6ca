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

/// What iceoryx2 (or the system under it) said: its own typed error, kept as the
/// [`std::error::Error::source`] of an [`IpcError`] so a caller can downcast it
/// (`PublisherCreateError`, `NodeCreationFailure`, ...) and an error chain prints it.
pub type Source = Box<dyn std::error::Error + Send + Sync + 'static>;

/// An error and its sources on one line, `outer: inner: ...`, as anyhow's `{:#}` prints
/// them: how a process or a client reports a failure ([`IpcError`]'s message names the
/// operation, iceoryx2's own error is its source).
pub fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut next = e.source();
    while let Some(s) = next {
        out.push_str(": ");
        out.push_str(&s.to_string());
        next = s.source();
    }
    out
}

/// A transport failure: which operation, on what, and iceoryx2's own error as the source
/// (iceoryx2's errors are many types, one per operation; a peer can act on the operation
/// and the name, a developer on the source). The message names the operation only: print
/// the chain (`runtime::chain`, anyhow's `{:#}`) to see the source too.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// A node, service or path name iceoryx2 does not accept.
    #[error("iceoryx2: invalid {what} {name:?}")]
    Name {
        /// Which kind of name.
        what: &'static str,
        /// The name.
        name: String,
        /// Why not.
        #[source]
        source: Source,
    },
    /// The process's node could not be created.
    #[error("iceoryx2: creating node {name}")]
    Node {
        /// The node name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: Source,
    },
    /// A service (a topic or its event) could not be opened or created.
    #[error("iceoryx2: opening service {service}")]
    Service {
        /// The service name.
        service: &'static str,
        /// iceoryx2's error.
        #[source]
        source: Source,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    #[error("iceoryx2: {port} on {service}")]
    Port {
        /// Which kind of port.
        port: &'static str,
        /// The service name.
        service: &'static str,
        /// iceoryx2's error.
        #[source]
        source: Source,
    },
    /// Loaning, sending or notifying failed.
    #[error("iceoryx2: {op} on {service}")]
    Send {
        /// `loan`, `send` or `notify`.
        op: &'static str,
        /// The service name.
        service: &'static str,
        /// iceoryx2's error.
        #[source]
        source: Source,
    },
    /// Receiving or waiting failed.
    #[error("iceoryx2: {op} on {service}")]
    Receive {
        /// `receive` or `wait`.
        op: &'static str,
        /// The service name.
        service: &'static str,
        /// iceoryx2's (or the system's) error.
        #[source]
        source: Source,
    },
    /// The base directory of the run's iceoryx2 files (`--ipc-base`) is too long for the
    /// Unix socket paths iceoryx2 makes under it (bad input: the message says the limit).
    #[error("iceoryx2: the base directory {} is too long for iceoryx2's Unix sockets: at most {max_chars} characters", base.display())]
    BaseTooLong {
        /// The base directory.
        base: std::path::PathBuf,
        /// Its longest allowed length [characters].
        max_chars: usize,
    },
    /// A file or directory of the run's domain could not be created, opened or locked.
    #[error("{what} {}", path.display())]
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

pub(crate) fn source(e: impl std::error::Error + Send + Sync + 'static) -> Source {
    Box::new(e)
}

/// Quiet iceoryx2's own console logging (errors only); call first in `main`.
pub fn quiet_logging() {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
}
