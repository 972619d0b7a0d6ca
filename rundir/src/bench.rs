//! `bench.json` of `hil bench realtime`: for each load, the machine's timer (cyclictest),
//! the bare iceoryx2 ring and the chain, measured in turns, with their latency histograms
//! at 1 us. Written by the bench, read by `hil plot DIR` to draw them again.

use crate::run::MachineFacts;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a row measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RowKind {
    /// cyclictest's wake-up latency at the plant's core, priority and rate: the machine.
    Cyclictest,
    /// The bare ring's turnaround (four processes, the chain's samples, no models): the
    /// transport.
    Ring,
    /// The chain's turnaround (the scenario in real time).
    Chain,
}

impl RowKind {
    /// Every kind, in the order a load's rows are measured.
    pub const ALL: [RowKind; 3] = [RowKind::Cyclictest, RowKind::Ring, RowKind::Chain];

    /// `cyclictest`, `ring`, `chain`: as in `bench.json`.
    pub fn name(self) -> &'static str {
        match self {
            RowKind::Cyclictest => "cyclictest",
            RowKind::Ring => "ring",
            RowKind::Chain => "chain",
        }
    }
}

/// One row of `bench.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The load during the row (`none`, `cpu`, `memory`, `io`, `hackbench`).
    pub load: String,
    /// What was measured.
    pub kind: RowKind,
    /// Median [us].
    pub p50_us: f64,
    /// 99th percentile [us].
    pub p99_us: f64,
    /// 99.9th percentile [us].
    pub p999_us: f64,
    /// Largest [us].
    pub max_us: f64,
    /// Frames (cyclictest: wake-ups) whose deadline was missed, per 10^4. cyclictest's
    /// "miss" is a wake-up later than the chain's turnaround budget (the period less
    /// `pipeline.plant_budget_us`): a frame the chain could not have made.
    pub misses_per_10k: f64,
    /// Samples the percentiles are of.
    pub samples: u64,
    /// The ring and the chain: their master's (the plant's) timer lateness, the quantity
    /// cyclictest measures, p99 [us].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wake_late_p99_us: Option<f64>,
    /// The chain: every miss has a cause in its summary.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub misses_attributed: Option<bool>,
    /// The chain: `completed`, or how and why its run ended early; the ring: how many of
    /// its misses woke late.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub status: Option<String>,
    /// The chain: its run directory; the ring: its master's result file (of the first
    /// slice; every slice's in `slice_runs`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<PathBuf>,
    /// Slices the row was measured in, in turns with the load's other rows
    /// (`hil bench realtime --slices`); its figures are of all of them.
    #[serde(default = "one")]
    pub slices: u32,
    /// The chain's and the ring's run of every slice, in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub slice_runs: Vec<PathBuf>,
    /// Every slice's own p99 [us], in order (empty with one slice): the chain's and the
    /// ring's of the same turn met the same spell of the host, so their ratio per turn
    /// tells the chain's cost from the host's noise better than the rows' alone.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub slice_p99_us: Vec<f64>,
    /// The latency histogram at 1 us: `[us, count]` for every microsecond with samples,
    /// ascending (cyclictest's own; the ring's and the chain's from their HdrHistograms,
    /// see `latency::microsecond_counts`), its slices' added. Its counts add up to
    /// `samples`, and the row's percentiles are this histogram's.
    #[serde(default)]
    pub histogram_us: Vec<[u64; 2]>,
    /// The chain: each stage's step time (`plant`, `sensor`, `controller`, `actuator`;
    /// the controller's on its controller frames), median over the slices [us]: the work
    /// the ring does not do (the sensor's, controller's and actuator's inside the
    /// turnaround, the plant's after it).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub compute_p50_us: BTreeMap<String, f64>,
    /// Likewise, 99th percentile [us].
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub compute_p99_us: BTreeMap<String, f64>,
}

fn one() -> u32 {
    1
}

/// `DIR/bench.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bench {
    /// Seconds per row (all its slices).
    pub seconds: f64,
    /// The scenario of the chain rows.
    pub scenario: String,
    /// Its `--set` overrides, in order (every row's).
    #[serde(default)]
    pub set: Vec<String>,
    /// The base rate [Hz] of every row.
    pub rate_hz: f64,
    /// Plant core (cyclictest runs there).
    pub core: Option<usize>,
    /// Plant SCHED_FIFO priority (cyclictest's too).
    pub priority: Option<u8>,
    /// Every row's idle states (`pipeline.realtime.cpu_idle`; cyclictest `--laptop` with
    /// `"os"`).
    #[serde(default)]
    pub cpu_idle: scenario::CpuIdle,
    /// The cores kept polling by idle-priority spinners in every row (`cpu_idle = "poll"`
    /// on a kernel with no cpuidle driver to read the latency request); empty: none.
    #[serde(default)]
    pub idle_spinners: Vec<usize>,
    /// How the chain's stages and the ring's nodes wake (`pipeline.wait` resolved:
    /// `futex` or `event`); `auto` in files from before it was recorded.
    #[serde(default)]
    pub wait: scenario::WaitStrategy,
    /// The rows, in the order run.
    pub rows: Vec<Row>,
    /// The machine.
    pub machine: MachineFacts,
}

impl Bench {
    /// The file name in a bench directory.
    pub const FILE: &'static str = "bench.json";

    /// Read `dir/bench.json`.
    pub fn read(dir: &Path) -> Result<Self, crate::summary::ReadError> {
        crate::summary::read(&dir.join(Self::FILE))
    }

    /// The loads, in the order run.
    pub fn loads(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for r in &self.rows {
            if !out.contains(&r.load.as_str()) {
                out.push(&r.load);
            }
        }
        out
    }

    /// The row of `load` and `kind`, if measured.
    pub fn row(&self, load: &str, kind: RowKind) -> Option<&Row> {
        self.rows.iter().find(|r| r.load == load && r.kind == kind)
    }
}
