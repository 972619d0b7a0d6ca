//! The small records of `summary.json` and `proc/<name>.json` that say how a run and its
//! processes ended, and on what machine. Data only: the launcher, the processes and
//! `hil doctor` fill them.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How a process ended, by its own account.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ReportStatus {
    /// It ran every frame it was given and left cleanly.
    Completed,
    /// It stopped early; `error` says why.
    #[default]
    Failed,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Every frame ran.
    Completed,
    /// It stopped early; the summary's `reason` says why.
    Aborted,
}

/// How a child ended.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChildExit {
    /// Exit code, if it exited.
    pub exit_code: Option<i32>,
    /// Signal that killed it, if any.
    pub signal: Option<String>,
    /// The launcher had to stop it (it did not end on its own).
    pub stopped_by_launcher: bool,
}

impl ChildExit {
    /// Exited with code 0.
    pub fn ok(&self) -> bool {
        self.exit_code == Some(0)
    }

    /// "killed by SIGKILL", "exited with code 1".
    pub fn describe(&self) -> String {
        match (&self.signal, self.exit_code) {
            (Some(sig), _) => format!("killed by {sig}"),
            (None, Some(c)) => format!("exited with code {c}"),
            (None, None) => "ended".into(),
        }
    }
}

/// The `recording` object of a summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingSummary {
    /// The `.rrd` file (none when only streaming): the flight, the same from run to run in
    /// lockstep.
    pub file: Option<String>,
    /// The timing file beside it (`run.timing.rrd`: latency per second, deadline misses),
    /// the same recording: open both (`rerun run.rrd run.timing.rrd`). Absent in older
    /// summaries.
    #[serde(default)]
    pub timing_file: Option<String>,
    /// Samples the recorder received per topic.
    pub samples_per_topic: BTreeMap<String, u64>,
    /// Samples lost on the way to it plus frames it could not rebuild.
    pub dropped: u64,
    /// Frame rows written.
    pub rows: u64,
    /// Every topic's FINAL marker arrived.
    pub complete: bool,
    /// Its own status (none when it wrote no report).
    pub status: Option<ReportStatus>,
    /// How it ended: "exited with code 0", "killed by SIGKILL".
    pub exit: String,
}

/// The machine a result was made on: what `summary.json` records as `machine`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MachineFacts {
    /// Host name.
    pub host: String,
    /// `uname -r`.
    pub kernel: String,
    /// `PREEMPT_RT`, `PREEMPT_DYNAMIC`, `PREEMPT`, `voluntary` or `none`, from the kernel.
    pub preemption: String,
    /// CPU model (`/proc/cpuinfo`).
    pub cpu_model: String,
    /// Online CPUs.
    pub cpus: usize,
    /// `/sys/devices/system/cpu/isolated` (empty: none).
    pub isolated_cores: String,
    /// `nohz_full=` of the kernel command line (empty: none).
    pub nohz_full: String,
    /// cpufreq governor of CPU 0 (`none`: no cpufreq, as in most VMs).
    pub governor: String,
    /// Whether this user may use SCHED_FIFO (tried).
    pub fifo_allowed: bool,
    /// Whether mlockall succeeds (tried).
    pub mlock_allowed: bool,
    /// `/proc/sys/kernel/sched_rt_runtime_us` (-1: RT throttling off).
    pub rt_runtime_us: i64,
    /// The cpuidle driver (`/sys/devices/system/cpu/cpuidle/current_driver`: `haltpoll`
    /// on KVM guests, `intel_idle`, `acpi_idle`; `none`).
    #[serde(default)]
    pub cpuidle_driver: String,
    /// Whether this user may hold `/dev/cpu_dma_latency` (`cpu_idle = "poll"`; tried).
    #[serde(default)]
    pub cpu_dma_latency_allowed: bool,
    /// `idle=` of the kernel command line (empty: none). `poll` keeps idle cores polling
    /// with or without a cpuidle driver; without one, `/dev/cpu_dma_latency` does nothing.
    #[serde(default)]
    pub idle: String,
}
