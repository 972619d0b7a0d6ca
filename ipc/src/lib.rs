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
mod ports;
pub mod run;
mod samples;

pub use ports::{Delivery, Endpoint, Pub, Sub, Topic, Wakeup, qos};
pub use run::{RunDomain, RunLock, StaleReport, remove_stale_runs};
pub use samples::*;

/// A transport failure, with what was being done.
#[derive(Debug, thiserror::Error)]
#[error("iceoryx2: {what}: {detail}")]
pub struct IpcError {
    /// What was being done.
    pub what: String,
    /// The underlying error.
    pub detail: String,
}

impl IpcError {
    /// Wrap an underlying error.
    pub fn new(what: impl Into<String>, e: impl std::fmt::Debug) -> Self {
        Self {
            what: what.into(),
            detail: format!("{e:?}"),
        }
    }

    /// An error without an underlying cause.
    pub fn msg(what: impl Into<String>) -> Self {
        Self {
            what: what.into(),
            detail: String::new(),
        }
    }
}

/// Quiet iceoryx2's own console logging (errors only); call first in `main`.
pub fn quiet_logging() {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
}
