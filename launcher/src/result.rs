//! What a run of the process set produced, and why one could not start.

use crate::children::{ChildExit, FindError, SpawnError};
use frame::Process;
use ipc::IpcError;
use latency::Percentiles;
use monitor::Miss;
use report::metrics::FlightSummary;
use runtime::report::Report;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use rundir::run::Status;

/// Everything a finished (or aborted) run produced.
pub struct RunResult {
    /// The run's id.
    pub run_id: ipc::RunId,
    /// Flight figures from the frames the monitor rebuilt.
    pub flight: FlightSummary,
    /// Frames rebuilt by the monitor.
    pub frames_seen: u64,
    /// Frames the monitor could not rebuild (a sample was dropped).
    pub frames_dropped: u64,
    /// Samples received per topic.
    pub samples_per_topic: BTreeMap<String, u64>,
    /// Samples missing between received ones per chain topic, in chain order.
    pub topic_gaps: [u64; 4],
    /// The same for the link's timing samples.
    pub link_gaps: u64,
    /// Wall time from START to the last frame [s].
    pub wall_time_s: f64,
    /// Completed or aborted.
    pub status: Status,
    /// Why it was aborted.
    pub reason: Option<String>,
    /// Exit of each child.
    pub exits: BTreeMap<Process, ChildExit>,
    /// Each child's report (`DIR/proc/<name>.json`), when it wrote one.
    pub reports: BTreeMap<Process, Report>,
    /// Deadline misses (plant's count).
    pub misses: u64,
    /// Late positions discarded (plant's count).
    pub late_discarded: u64,
    /// Files of the run left in /dev/shm or iceoryx2's directory after clean-up.
    pub leftovers: Vec<PathBuf>,
    /// Stale runs removed at start.
    pub stale_removed: usize,
    /// Latency percentiles per measurement.
    pub latency: BTreeMap<String, Percentiles>,
    /// Whether a recorder ran.
    pub recorded: bool,
    /// The interval logs written (`DIR/latency/*.hlog`).
    pub latency_logs: Vec<PathBuf>,
    /// Misses per cause.
    pub miss_causes: BTreeMap<monitor::MissCause, u64>,
    /// The first misses, explained.
    pub miss_list: Vec<Miss>,
    /// Output files that could not be written completely.
    pub file_errors: Vec<String>,
    /// Lockstep: the core the chain's stages shared (`None`: unpinned).
    pub chain_core: Option<usize>,
    /// Real time: the cores the launcher's idle-priority spinners kept polling.
    pub idle_spinners: Vec<usize>,
    /// What the launcher itself warns of (beside the processes' scheduling warnings).
    pub launcher_warnings: Vec<String>,
    /// An external controller's name for itself (its iceoryx2 node).
    pub controller_name: Option<String>,
    /// The external controller never attached (bad input: exit code 2).
    pub attach_failed: bool,
}

/// Misses listed one by one in the summary (all are counted by cause).
pub const MAX_MISSES_LISTED: usize = 1000;

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// A process binary is missing.
    #[error(transparent)]
    Find(#[from] FindError),
    /// The run's iceoryx2 domain or the launcher's ports could not be set up.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// A file or directory of the run could not be written (the system's error is the
    /// source, printed once by `{:#}`).
    #[error("{what} {}", path.display())]
    Io {
        /// `creating`, `writing`.
        what: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// A child could not be started.
    #[error(transparent)]
    Spawn(#[from] SpawnError),
    /// The scenario's initial condition could not be trimmed.
    #[error("initial trim: {0}")]
    Trim(f16_model::TrimError),
}

/// The trim's error is in the message, not a source: a chain prints it once.
impl From<f16_model::TrimError> for LaunchError {
    fn from(e: f16_model::TrimError) -> Self {
        Self::Trim(e)
    }
}

pub(crate) fn io_err(
    what: &'static str,
    path: &Path,
) -> impl FnOnce(std::io::Error) -> LaunchError {
    let path = path.to_owned();
    move |source| LaunchError::Io { what, path, source }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The chain as `hil` prints it (anyhow's `{:#}`: each source after a colon).
    fn chain(e: &dyn std::error::Error) -> String {
        let mut s = e.to_string();
        let mut next = e.source();
        while let Some(c) = next {
            s += &format!(": {c}");
            next = c.source();
        }
        s
    }

    #[test]
    fn a_write_error_names_the_file_and_the_cause_once() {
        let e = io_err("writing", Path::new("/run/summary.json"))(std::io::Error::other(
            "no space left",
        ));
        let s = chain(&e);
        assert_eq!(s, "writing /run/summary.json: no space left");
    }

    #[test]
    fn a_trim_failure_is_printed_once() {
        let mut s = scenario::builtin("case1").unwrap();
        s.flight.vt_ft_s = 160.0;
        s.flight.altitude_ft = 45_000.0;
        let trim = s.trim().unwrap_err();
        let why = trim.to_string();
        for e in [
            chain(&LaunchError::from(trim.clone())),
            chain(&crate::sim_feed::FeedError::from(trim)),
        ] {
            assert_eq!(e, format!("initial trim: {why}"));
        }
    }
}
