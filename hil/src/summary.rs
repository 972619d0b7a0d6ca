//! `summary.json`: what a run reports, typed on both sides (the commands write it, tests
//! and tools read it back as these types).

use crate::children::ChildExit;
use crate::launcher::{RunResult, Status};
use crate::recording::RecordingSummary;
use latency::Percentiles;
pub use monitor::{Miss, MissCause};
use report::metrics::{Ame, ControllerFigures, FlightSummary, NnFigures, SurfaceSet, TrackingSet};
use runtime::report::{Report, StageReport};
use scenario::{Mode, Process, Scenario};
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
    /// AME.
    pub ame: Ame,
    /// Networks.
    pub nn: NnFigures,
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
    pub machine: Option<crate::doctor::MachineFacts>,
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
    pub causes: BTreeMap<monitor::MissCause, u64>,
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
    pub run_id: ipc::RunId,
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
    pub machine: Option<crate::doctor::MachineFacts>,
    /// Scheduling warnings of the processes (deduplicated).
    pub warnings: Vec<String>,
    /// Lockstep: the core the chain's four stages shared, held for the run
    /// (`pipeline.lockstep.share_core`; each process's `placement` says where it ran).
    /// Null: unpinned (real time, `share_core = false`, `wait = "spin"`, or other runs held
    /// every core).
    #[serde(default)]
    pub chain_core: Option<usize>,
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

impl LinkSummary {
    fn of(r: &RunResult) -> Option<Self> {
        match r.reports.get(&Process::Link).map(|v| &v.extra) {
            Some(StageReport::Link(l)) => Some(Self {
                endpoint: l.endpoint.clone(),
                tls: l.tls,
                peer: l.peer.clone(),
                sent: l.sent,
                received: l.received,
                gaps: l.gaps,
                measured_on: "link_rtt, link_network and the plant host's hops on the plant \
                              host's clock; hop_link_controller, compute_controller and \
                              hop_controller_link on the controller host's, as durations"
                    .into(),
            }),
            _ => None,
        }
    }
}

impl RunSummary {
    /// Whether the run passed: completed, within its miss budget, every file written.
    pub fn passed(&self) -> bool {
        self.status == Status::Completed
            && self.deadline.verdict == Verdict::Pass
            && self.file_errors.is_empty()
    }

    /// The summary of a finished run.
    pub fn new(s: &Scenario, r: &RunResult) -> Self {
        let plant = match r.reports.get(&Process::Plant) {
            Some(Report {
                status,
                frames,
                extra: StageReport::Plant(p),
                ..
            }) => Some((*status, *frames, p)),
            _ => None,
        };
        let diverged_at_s = plant.and_then(|p| p.2.diverged_at_s);
        let (mut status, mut reason) = (r.status, r.reason.clone());
        if diverged_at_s.is_some() {
            status = Status::Aborted;
            reason = Some("diverged".into());
        }
        // The plant's count when it completed; otherwise the frames the monitor rebuilt.
        let frames = plant
            .filter(|p| p.0 == runtime::ReportStatus::Completed)
            .map_or(r.flight.frames, |p| p.1);
        let sim_time_s = frames as f64 * s.base_period_s();
        let budget = s.pipeline.max_misses;
        Self {
            scenario: s.name.clone(),
            mode: s.pipeline.mode.into(),
            run_id: r.run_id,
            seed: s.seed,
            status,
            reason,
            frames,
            sim_time_s,
            wall_time_s: r.wall_time_s,
            realtime_factor: sim_time_s / r.wall_time_s.max(1e-9),
            trajectory_digest: plant.map_or_else(
                || r.flight.trajectory_digest.clone(),
                |p| p.2.trajectory_digest.clone(),
            ),
            diverged: diverged_at_s.is_some(),
            diverged_at_s,
            diverged_reason: plant.and_then(|p| p.2.diverged_reason.clone()),
            deadline: Deadline::new(r, budget, status),
            latency_ns: r.latency.clone(),
            accounting: crate::accounting::account(&crate::accounting::Counts {
                schedule: frame::Schedule::of(s),
                frames,
                completed: status == Status::Completed,
                latency: &r.latency,
                misses: r.misses,
                reports: &r.reports,
                topic_gaps: r.topic_gaps,
                link_gaps: r.link_gaps,
            }),
            latency_logs: r
                .latency_logs
                .iter()
                .map(|p| p.display().to_string())
                .collect(),
            flight: (&r.flight).into(),
            monitor: MonitorFigures {
                frames_seen: r.frames_seen,
                frames_dropped: r.frames_dropped,
                samples_per_topic: r.samples_per_topic.clone(),
                gaps_per_topic: monitor::by_topic_name(r.topic_gaps),
                trajectory_digest: r.flight.trajectory_digest.clone(),
            },
            recording: r
                .exits
                .get(&Process::Recorder)
                .map(|exit| RecordingSummary::new(exit, r.reports.get(&Process::Recorder))),
            processes: processes(r),
            link: LinkSummary::of(r),
            machine: Some(crate::doctor::MachineFacts::gather()),
            warnings: warnings(r),
            chain_core: r.chain_core,
            stale_runs_removed: r.stale_removed,
            leftover_files: r
                .leftovers
                .iter()
                .map(|p| p.display().to_string())
                .collect(),
            file_errors: r.file_errors.clone(),
        }
    }
}

impl Deadline {
    fn new(r: &RunResult, budget: u64, status: Status) -> Self {
        Self {
            misses: r.misses,
            late_discarded: r.late_discarded,
            budget,
            // An aborted run did not meet its deadlines to the end: it cannot pass.
            verdict: if r.misses <= budget && status == Status::Completed {
                Verdict::Pass
            } else {
                Verdict::Fail
            },
            causes: r.miss_causes.clone(),
            miss_list: r.miss_list.clone(),
        }
    }
}

/// Each process of the run, with how it ended and its report.
fn processes(r: &RunResult) -> BTreeMap<Process, ProcessInfo> {
    Process::CHAIN
        .iter()
        .copied()
        .chain(r.recorded.then_some(Process::Recorder))
        .chain(
            r.exits
                .contains_key(&Process::Link)
                .then_some(Process::Link),
        )
        .map(|p| {
            let info = ProcessInfo {
                exit: r.exits.get(&p).cloned(),
                report: r.reports.get(&p).cloned(),
            };
            (p, info)
        })
        .collect()
}

/// The processes' scheduling warnings, deduplicated.
fn warnings(r: &RunResult) -> Vec<String> {
    let mut w: Vec<String> = r
        .reports
        .values()
        .flat_map(|v| v.warnings.iter().cloned())
        .collect();
    w.sort();
    w.dedup();
    w
}

/// Read a `summary.json` back.
pub fn read<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}
