//! `hil run`: the scenario through the real process set, with `summary.json`,
//! `trajectory.csv`, per-process reports and logs, and the deadline verdict.

use crate::cli::{CliError, RunArgs};
use crate::launcher::{ChildExit, RunResult, launch};
use crate::sim_cmd::{
    FlightFields, flight_table, prepare_out_dir, resolve_scenario, write_config, write_json,
};
use scenario::Mode;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

/// Deadline figures of a run.
#[derive(Debug, Clone, Serialize)]
pub struct Deadline {
    /// Frames whose surfaces were late (the plant integrated with the held positions).
    pub misses: u64,
    /// Late surface samples discarded when they arrived.
    pub late_discarded: u64,
    /// Misses allowed.
    pub budget: u64,
    /// "pass" when misses <= budget.
    pub verdict: &'static str,
    /// Misses per cause: `plant_woke_late` (the machine's scheduler), `no_positions`, or the
    /// stage measurement that took longest.
    pub causes: BTreeMap<&'static str, u64>,
    /// Every miss (up to 1000), explained.
    pub miss_list: Vec<report::assemble::Miss>,
}

/// What the monitor saw.
#[derive(Debug, Clone, Serialize)]
pub struct MonitorFigures {
    /// Frames rebuilt from the topics.
    pub frames_seen: u64,
    /// Frames it could not rebuild (a sample was dropped on the way to it).
    pub frames_dropped: u64,
    /// Samples received per topic.
    pub samples_per_topic: BTreeMap<&'static str, u64>,
    /// The trajectory digest of the states the monitor received.
    pub trajectory_digest: String,
}

/// One process in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessInfo {
    /// How it ended.
    #[serde(flatten)]
    pub exit: Option<ChildExit>,
    /// Its own report (`proc/<name>.json`).
    pub report: Option<serde_json::Value>,
}

/// `summary.json` of `hil run`.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// "lockstep" or "realtime".
    pub mode: &'static str,
    /// Run id (hex) of the iceoryx2 domain.
    pub run_id: String,
    /// Seed.
    pub seed: u64,
    /// "completed" or "aborted".
    pub status: &'static str,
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
    pub latency_ns: BTreeMap<&'static str, crate::latency::Percentiles>,
    /// The HdrHistogram interval logs, one per measurement (`latency/<name>.hlog`).
    pub latency_logs: Vec<String>,
    /// Flight figures (from the monitor's frames).
    #[serde(flatten)]
    pub flight: FlightFields,
    /// What the monitor saw.
    pub monitor: MonitorFigures,
    /// What the recorder wrote (null without a recorder).
    pub recording: Option<serde_json::Value>,
    /// Each process: exit and report.
    pub processes: BTreeMap<&'static str, ProcessInfo>,
    /// Scheduling warnings of the processes (deduplicated).
    pub warnings: Vec<String>,
    /// Stale runs cleaned up before this one started.
    pub stale_runs_removed: usize,
    /// Files of this run left behind after clean-up (should be empty).
    pub leftover_files: Vec<String>,
    /// Output files that could not be written completely (e.g. a full disk).
    pub file_errors: Vec<String>,
}

/// `hil run`.
pub fn run(a: &RunArgs) -> Result<ExitCode, CliError> {
    let mut s = resolve_scenario(&a.scenario, a.nn)?;
    if let Some(m) = a.mode {
        s.pipeline.mode = m.into();
    }
    if let Some(d) = a.duration {
        s.duration_s = d;
    }
    if let Some(n) = a.max_misses {
        s.pipeline.max_misses = n;
    }
    s.validate()
        .map_err(|e| CliError::Usage(format!("after the command-line overrides: {e}")))?;
    let mode = match s.pipeline.mode {
        Mode::Lockstep => "lockstep",
        Mode::Realtime => "realtime",
    };
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&s.name).join(mode));
    prepare_out_dir(&dir)?;
    let config = write_config(&s, &dir)?;
    let config = std::fs::canonicalize(&config).unwrap_or(config);
    let dir = std::fs::canonicalize(&dir).unwrap_or(dir);
    runtime::signals::install();
    let recording = a.record.recording(&dir);
    let r = launch(&s, &config, &dir, &a.ipc_base, &recording)
        .map_err(|e| CliError::Failed(e.into()))?;
    let mut summary = summarise(&s, mode, &r);
    if let Err(e) = write_json(&dir.join("summary.json"), &summary) {
        let msg = match e {
            CliError::Failed(e) => format!("{e:#}"),
            CliError::Usage(m) => m,
        };
        summary.file_errors.push(msg);
    }
    print(&summary, &dir);
    for e in &summary.file_errors {
        runtime::complain!("error: output: {e}");
    }
    let ok = summary.status == "completed"
        && summary.deadline.verdict == "pass"
        && summary.file_errors.is_empty();
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn summarise(s: &scenario::Scenario, mode: &'static str, r: &RunResult) -> RunSummary {
    let plant = r.reports.get("plant");
    let extra = |k: &str| {
        plant
            .and_then(|p| p.get("extra"))
            .and_then(|e| e.get(k))
            .cloned()
    };
    let plant_digest = extra("trajectory_digest").and_then(|v| v.as_str().map(String::from));
    let plant_frames = plant.and_then(|p| p.get("frames")).and_then(|v| v.as_u64());
    let diverged_at_s = extra("diverged_at_s").and_then(|v| v.as_f64());
    let diverged_reason = extra("diverged_reason").and_then(|v| v.as_str().map(String::from));
    let (mut status, mut reason) = (r.status, r.reason.clone());
    if diverged_at_s.is_some() {
        status = "aborted";
        reason = Some("diverged".into());
    }
    // The plant's count when it completed; otherwise the frames the monitor rebuilt.
    let plant_completed =
        plant.and_then(|p| p.get("status")).and_then(|v| v.as_str()) == Some("completed");
    let frames = plant_frames
        .filter(|_| plant_completed)
        .unwrap_or(r.flight.frames);
    let sim_time_s = frames as f64 * s.base_period_s();
    let mut warnings: Vec<String> = r
        .reports
        .values()
        .filter_map(|v| v.get("warnings")?.as_array().cloned())
        .flatten()
        .filter_map(|w| w.as_str().map(String::from))
        .collect();
    warnings.sort();
    warnings.dedup();
    let mut processes = BTreeMap::new();
    for name in crate::launcher::PROCESSES
        .iter()
        .copied()
        .chain(r.recorded.then_some("recorder"))
    {
        processes.insert(
            name,
            ProcessInfo {
                exit: r.exits.get(name).cloned(),
                report: r.reports.get(name).cloned(),
            },
        );
    }
    let budget = s.pipeline.max_misses;
    RunSummary {
        scenario: s.name.clone(),
        mode,
        run_id: format!("{:016x}", r.run_id),
        seed: s.seed,
        status,
        reason,
        frames,
        sim_time_s,
        wall_time_s: r.wall_time_s,
        realtime_factor: sim_time_s / r.wall_time_s.max(1e-9),
        trajectory_digest: plant_digest.unwrap_or_else(|| r.flight.trajectory_digest.clone()),
        diverged: diverged_at_s.is_some(),
        diverged_at_s,
        diverged_reason,
        deadline: Deadline {
            misses: r.misses,
            late_discarded: r.late_discarded,
            budget,
            // An aborted run did not meet its deadlines to the end: it cannot pass.
            verdict: if r.misses <= budget && status == "completed" {
                "pass"
            } else {
                "fail"
            },
            causes: r.miss_causes.clone(),
            miss_list: r.miss_list.clone(),
        },
        latency_ns: r.latency.clone(),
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
            trajectory_digest: r.flight.trajectory_digest.clone(),
        },
        recording: r
            .exits
            .get("recorder")
            .map(|exit| crate::sim_cmd::recording_json(exit, r.reports.get("recorder"))),
        processes,
        warnings,
        stale_runs_removed: r.stale_removed,
        leftover_files: r
            .leftovers
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
        file_errors: r.file_errors.clone(),
    }
}

fn print(s: &RunSummary, dir: &std::path::Path) {
    runtime::say!(
        "hil run {} ({}, nn {}): {} frames, {:.3} s simulated in {:.3} s ({:.1}x real time)",
        s.scenario,
        s.mode,
        if s.flight.nn.enabled { "on" } else { "off" },
        s.frames,
        s.sim_time_s,
        s.wall_time_s,
        s.realtime_factor
    );
    runtime::say_inline!("{}", flight_table(&s.flight, None));
    runtime::say_inline!("{}", crate::latency::table(&s.latency_ns));
    for w in &s.warnings {
        runtime::say!("warning: {w}");
    }
    if let Some(rec) = &s.recording {
        runtime::say!(
            "recording {} ({} rows, {} dropped)",
            rec["file"].as_str().unwrap_or("(live only)"),
            rec["rows"],
            rec["dropped"]
        );
    }
    if s.monitor.frames_dropped > 0 {
        runtime::say!(
            "monitor: {} frames could not be rebuilt (samples dropped)",
            s.monitor.frames_dropped
        );
    }
    for m in s.deadline.miss_list.iter().take(10) {
        runtime::say!(
            "miss at frame {} ({:.3} s): {}",
            m.frame,
            m.frame as f64 * s.sim_time_s / s.frames.max(1) as f64,
            m.explanation
        );
    }
    if s.deadline.misses > 10 {
        runtime::say!(
            "... {} misses in all; by cause: {:?}",
            s.deadline.misses,
            s.deadline.causes
        );
    }
    runtime::say!("trajectory_digest {}", s.trajectory_digest);
    runtime::say!("wrote {}", dir.display());
    runtime::say!(
        "status {}{}; deadline misses {} (budget {}), late samples discarded {}: verdict {}",
        s.status,
        s.reason
            .as_ref()
            .map(|r| format!(" ({r})"))
            .unwrap_or_default(),
        s.deadline.misses,
        s.deadline.budget,
        s.deadline.late_discarded,
        s.deadline.verdict.to_uppercase()
    );
}
