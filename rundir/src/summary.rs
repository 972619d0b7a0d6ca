//! `summary.json`: what a run reports, typed on both sides (the commands write it, tests
//! and tools read it back as these types).

pub use crate::deadline::{Miss, MissCause};
use crate::id::RunId;
use crate::process::Report;
pub use crate::run::Status;
use crate::run::{ChildExit, MachineFacts, RecordingSummary};
use latency::Percentiles;
use report::metrics::{Ame, ControllerFigures, FlightSummary, NnFigures, SurfaceSet, TrackingSet};
use scenario::{Mode, Process};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which command made a summary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunMode {
    /// `hil sim`: one process.
    Sim,
    /// `hil run`, lockstep.
    Lockstep,
    /// `hil run`, real time.
    Realtime,
}

impl From<Mode> for RunMode {
    fn from(m: Mode) -> Self {
        match m {
            Mode::Lockstep => RunMode::Lockstep,
            Mode::Realtime => RunMode::Realtime,
        }
    }
}

impl RunMode {
    /// `sim`, `lockstep`, `realtime`.
    pub fn name(self) -> &'static str {
        match self {
            RunMode::Sim => "sim",
            RunMode::Lockstep => "lockstep",
            RunMode::Realtime => "realtime",
        }
    }
}

/// The deadline verdict of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Completed within its miss budget.
    Pass,
    /// Over budget, or aborted.
    Fail,
}

/// The flight fields shared by every mode's summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightFields {
    /// Tracking.
    pub tracking: TrackingSet,
    /// Surfaces.
    pub surfaces: SurfaceSet,
    /// AME of the built-in law's nominal model (none for an external controller).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ame: Option<Ame>,
    /// The built-in law's networks (none for an external controller).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nn: Option<NnFigures>,
    /// The control law itself (conditioning, the fast-subsystem estimator).
    pub controller: ControllerFigures,
}

impl From<&FlightSummary> for FlightFields {
    fn from(f: &FlightSummary) -> Self {
        Self {
            tracking: f.tracking,
            surfaces: f.surfaces,
            ame: f.ame,
            nn: f.nn,
            controller: f.controller.clone(),
        }
    }
}

/// Flight figures of a comparison run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// Tracking with the networks off.
    pub tracking: TrackingSet,
    /// Surface use with the networks off.
    pub surfaces: SurfaceSet,
    /// Its trajectory digest.
    pub trajectory_digest: String,
    /// Whether it diverged.
    pub diverged: bool,
}

/// `baseline rms_post / nn rms_post` per channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Improvement {
    /// Alpha.
    pub alpha: Option<f64>,
    /// Beta.
    pub beta: Option<f64>,
    /// Phi.
    pub phi: Option<f64>,
}

/// `summary.json` of `hil sim`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimSummary {
    /// Scenario name.
    pub scenario: String,
    /// Always `sim`.
    pub mode: RunMode,
    /// Seed of the run.
    pub seed: u64,
    /// Base frames simulated.
    pub frames: u64,
    /// Simulated time [s].
    pub sim_time_s: f64,
    /// Wall-clock time of the frame loop [s].
    pub wall_time_s: f64,
    /// `sim_time_s / wall_time_s`.
    pub realtime_factor: f64,
    /// SHA-256 of the state at every frame.
    pub trajectory_digest: String,
    /// The plant left its envelope.
    pub diverged: bool,
    /// When (null if it did not).
    pub diverged_at_s: Option<f64>,
    /// What left the envelope.
    pub diverged_reason: Option<String>,
    /// Flight figures.
    #[serde(flatten)]
    pub flight: FlightFields,
    /// The same run with the networks off (with `--compare-baseline`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline: Option<Baseline>,
    /// Baseline RMS-after-damage over this run's (with `--compare-baseline`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub improvement: Option<Improvement>,
    /// The same run with the null model, each network one adaptive bias (`nn = "bias"`,
    /// with `--compare-baseline`): what the networks must beat.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias: Option<Baseline>,
    /// What the recorder wrote (null without a recording).
    pub recording: Option<RecordingSummary>,
    /// The machine that made it (`hil doctor`'s facts; absent in older files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub machine: Option<MachineFacts>,
}

/// Deadline figures of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Deadline {
    /// Frames whose surfaces were late (the plant integrated with the held positions).
    pub misses: u64,
    /// Late surface samples discarded when they arrived.
    pub late_discarded: u64,
    /// Misses allowed.
    pub budget: u64,
    /// Pass when completed with misses <= budget.
    pub verdict: Verdict,
    /// Misses per cause.
    pub causes: BTreeMap<MissCause, u64>,
    /// Every miss (up to 1000), explained.
    pub miss_list: Vec<Miss>,
}

/// What the monitor saw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonitorFigures {
    /// Frames rebuilt from the topics.
    pub frames_seen: u64,
    /// Frames it could not rebuild (a sample was dropped on the way to it).
    pub frames_dropped: u64,
    /// Samples received per topic.
    pub samples_per_topic: BTreeMap<String, u64>,
    /// Samples missing between received ones per chain topic (a stage skipped them, or
    /// the launcher's queue lost them; `accounting` tells which).
    #[serde(default)]
    pub gaps_per_topic: BTreeMap<String, u64>,
    /// The trajectory digest of the states the monitor received.
    pub trajectory_digest: String,
}

/// One process in the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcessInfo {
    /// How it ended.
    pub exit: Option<ChildExit>,
    /// Its own report (`proc/<name>.json`).
    pub report: Option<Report>,
}

/// `summary.json` of `hil run`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Lockstep or real time.
    pub mode: RunMode,
    /// Run id of the iceoryx2 domain (16 hex digits).
    pub run_id: RunId,
    /// Seed.
    pub seed: u64,
    /// Completed or aborted.
    pub status: Status,
    /// Why it was aborted.
    pub reason: Option<String>,
    /// Frames run by the plant.
    pub frames: u64,
    /// Simulated time [s].
    pub sim_time_s: f64,
    /// Wall time from start to the last frame [s].
    pub wall_time_s: f64,
    /// `sim_time_s / wall_time_s`.
    pub realtime_factor: f64,
    /// SHA-256 of the state at every frame, as the plant integrated it.
    pub trajectory_digest: String,
    /// The plant left its envelope.
    pub diverged: bool,
    /// When.
    pub diverged_at_s: Option<f64>,
    /// What left the envelope.
    pub diverged_reason: Option<String>,
    /// Deadline figures and verdict.
    pub deadline: Deadline,
    /// Latency percentiles per measurement [ns].
    pub latency_ns: BTreeMap<String, Percentiles>,
    /// Per measurement: samples expected, measured, and why each missing one is missing
    /// (`measured + missing = expected` unless `unexplained` says otherwise).
    #[serde(default)]
    pub accounting: BTreeMap<String, crate::accounting::Accounting>,
    /// The HdrHistogram interval logs, one per measurement (`latency/<name>.hlog`).
    pub latency_logs: Vec<String>,
    /// Flight figures (from the monitor's frames).
    #[serde(flatten)]
    pub flight: FlightFields,
    /// What the monitor saw.
    pub monitor: MonitorFigures,
    /// What the recorder wrote (null without a recorder).
    pub recording: Option<RecordingSummary>,
    /// Each process: exit and report.
    pub processes: BTreeMap<Process, ProcessInfo>,
    /// The link to the controller host (runs with `controller = "remote"` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkSummary>,
    /// The machine that made it (`hil doctor`'s facts; absent in older files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub machine: Option<MachineFacts>,
    /// Scheduling warnings of the launcher and the processes (deduplicated).
    pub warnings: Vec<String>,
    /// Lockstep: the core the chain's four stages shared, held for the run
    /// (`pipeline.lockstep.share_core`; each process's `placement` says where it ran).
    /// Null: unpinned (real time, `share_core = false`, `wait = "spin"`, or other runs held
    /// every core).
    #[serde(default)]
    pub chain_core: Option<usize>,
    /// Real time: the cores kept polling by the launcher's idle-priority spinners
    /// (`cpu_idle = "poll"` on a kernel with no cpuidle driver to read the stages' latency
    /// request); empty: none ran.
    #[serde(default)]
    pub idle_spinners: Vec<usize>,
    /// Stale runs cleaned up before this one started.
    pub stale_runs_removed: usize,
    /// Files of this run left behind after clean-up (should be empty).
    pub leftover_files: Vec<String>,
    /// Output files that could not be written completely (e.g. a full disk).
    pub file_errors: Vec<String>,
}

/// The link to a controller on another host, as the plant host's link reported it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkSummary {
    /// The Zenoh endpoint the plant host listened on.
    pub endpoint: String,
    /// TLS was on.
    pub tls: bool,
    /// The controller host's name, as it said hello.
    pub peer: Option<String>,
    /// Messages sent to the controller host (measurements and run control).
    pub sent: u64,
    /// Messages received from it (commands).
    pub received: u64,
    /// Messages missing between received ones.
    pub gaps: u64,
    /// Which clock each latency figure is on.
    pub measured_on: String,
}

impl RunSummary {
    /// Whether the run passed: completed, within its miss budget, every file written.
    pub fn passed(&self) -> bool {
        self.status == Status::Completed
            && self.deadline.verdict == Verdict::Pass
            && self.file_errors.is_empty()
    }
}

/// A JSON file of the run directory that cannot be read back.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The OS refused (missing, unreadable).
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Not JSON of this type (cut short, another version's, not hil's).
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: std::path::PathBuf,
        /// Where and what.
        source: serde_json::Error,
    },
}

/// Read a JSON file of the run directory back (`summary.json`, `hello.json`, ...).
pub fn read<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T, ReadError> {
    let text = std::fs::read_to_string(path).map_err(|source| ReadError::Io {
        path: path.into(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|source| ReadError::Json {
        path: path.into(),
        source,
    })
}
