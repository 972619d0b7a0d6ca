//! `proc/<name>.json`: what each process leaves for the launcher when it ends, typed on
//! both sides (the process writes it, the launcher and the tests read it back). Data only:
//! `runtime` fills it.

pub use crate::run::ReportStatus;
use scenario::Process;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Counters of rejected and discarded input.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct InboxCounters {
    /// Samples accepted.
    pub accepted: u64,
    /// Samples of another run (wrong run id).
    pub wrong_run: u64,
    /// Samples with non-finite values.
    pub non_finite: u64,
    /// Samples of a frame already passed (late), discarded.
    pub late: u64,
    /// Frames skipped because a newer one arrived first (real-time only).
    pub skipped: u64,
    /// Of the skipped frames, those on which the stage waits for an input
    /// (`frame::Schedule::consumes`): inputs that never came (`runtime::Inbox::skips_of`).
    #[serde(default)]
    pub skipped_inputs: u64,
    /// Of the skipped frames, those on which the stage's model steps
    /// (`frame::Schedule::runs`; the controller's controller frames;
    /// `runtime::Inbox::skips_of`).
    #[serde(default)]
    pub skipped_steps: u64,
}

impl InboxCounters {
    /// Rejected samples of any kind.
    pub fn rejected(&self) -> u64 {
        self.wrong_run + self.non_finite
    }
}

/// Where a process ran, as the OS has it: what `proc/<name>.json` reports.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Placement {
    /// The cores it may run on (`sched_getaffinity`).
    pub cores: Vec<usize>,
    /// Its scheduling policy: `other`, `batch`, `idle`, `fifo` or `rr`.
    pub policy: String,
    /// The idle exit latency it held on `/dev/cpu_dma_latency` [us] (`pipeline.realtime.
    /// cpu_idle = "poll"`: 0, every core kept out of idle states); `None`: no request.
    #[serde(default)]
    pub cpu_dma_latency_us: Option<u32>,
}

/// A process's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Which process.
    pub process: Process,
    /// Completed or failed.
    pub status: ReportStatus,
    /// The error, when failed.
    pub error: Option<String>,
    /// Frames handled.
    pub frames: u64,
    /// Input counters.
    pub inbox: InboxCounters,
    /// Scheduling warnings.
    pub warnings: Vec<String>,
    /// CPU time the process used, user and system, start-up included [s]: with `frames`,
    /// what a stage costs per frame (`hil bench pipeline` and the README quote it).
    #[serde(default)]
    pub cpu_s: CpuTime,
    /// Where it ran at the end (cores allowed, scheduling policy).
    #[serde(default)]
    pub placement: Placement,
    /// What only this stage knows.
    pub extra: StageReport,
}

/// CPU time of a process so far (`getrusage(RUSAGE_SELF)`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct CpuTime {
    /// In user space [s].
    pub user: f64,
    /// In the kernel on its behalf [s].
    pub system: f64,
}

/// The stage-specific part of a report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "stage", rename_all = "lowercase")]
pub enum StageReport {
    /// The plant.
    Plant(PlantReport),
    /// The controller.
    Controller(ControllerReport),
    /// The actuators.
    Actuator(ActuatorReport),
    /// The recorder.
    Recorder(RecorderReport),
    /// The link to the controller host (either side).
    Link(LinkReport),
    /// Nothing beyond the common fields (the sensor, or a process that failed early).
    #[default]
    None,
}

/// The link's own figures.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct LinkReport {
    /// `plant` (the listening side) or `controller`.
    pub side: String,
    /// The Zenoh endpoint.
    pub endpoint: String,
    /// The far side's name (its host and process), once it said hello.
    pub peer: Option<String>,
    /// Messages sent over the link.
    pub sent: u64,
    /// Messages received.
    pub received: u64,
    /// Messages missing between received ones (sequence gaps).
    pub gaps: u64,
    /// Frame samples sent: on the plant host the measurements of controller frames, on
    /// the controller host the commands (FINAL markers not counted).
    #[serde(default)]
    pub frames_sent: u64,
    /// Frame samples received: commands on the plant host, measurements on the controller
    /// host (FINAL markers not counted).
    #[serde(default)]
    pub frames_received: u64,
    /// The link ran over TLS.
    pub tls: bool,
}

/// The plant's own figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct PlantReport {
    /// SHA-256 of x(t_k) at every frame, as the plant integrated it.
    pub trajectory_digest: String,
    /// Deadline misses.
    pub misses: u64,
    /// Late positions discarded.
    pub late_discarded: u64,
    /// Largest wake-up lateness [ns] (real time).
    pub max_wake_late_ns: u64,
    /// How late after the launcher's t0 the plant had its START in hand [ns] (real time;
    /// 0 when it was in time). From half the frame budget on, frame 0 starts one period
    /// after receipt instead of at t0 (with a warning), so a late START is not a burst of
    /// misses.
    #[serde(default)]
    pub start_late_ns: u64,
    /// When the plant left its envelope, if it did [s].
    pub diverged_at_s: Option<f64>,
    /// What left the envelope.
    pub diverged_reason: Option<String>,
}

/// The controller's own figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct ControllerReport {
    /// Control-law steps run.
    pub controller_steps: u64,
    /// Steps that held the last command (ill-conditioned G1 or G2).
    pub held_steps: u64,
    /// Steps rehearsed on the spare copy before they were due
    /// (`pipeline.realtime.rehearse_controller`).
    #[serde(default)]
    pub rehearsals: u64,
    /// The spare fell too far behind (frames lost to misses) and was given up.
    #[serde(default)]
    pub rehearsal_lost: bool,
}

/// The actuators' own figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct ActuatorReport {
    /// Transport delay in base frames.
    pub delay_frames: u64,
}

/// What the recorder wrote.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RecorderReport {
    /// Samples received per topic.
    pub samples_per_topic: BTreeMap<String, u64>,
    /// Samples lost on the way to it (gaps) plus frames it could not rebuild.
    pub dropped: u64,
    /// Frames it could not rebuild.
    pub frames_dropped: u64,
    /// Samples skipped per topic.
    pub gaps_per_topic: BTreeMap<String, u64>,
    /// Frame rows written.
    pub rows: u64,
    /// Deadline misses written as events.
    pub deadline_misses_logged: u64,
    /// Every topic's FINAL marker arrived.
    pub complete: bool,
    /// The `.rrd` file, when writing one.
    pub file: Option<String>,
    /// Its timing file (latency per second, deadline misses: the wall-clock data), the
    /// same recording in a file of its own (absent in older reports).
    #[serde(default)]
    pub timing_file: Option<String>,
}
