//! `summary.json` of `hil run` from what the launcher's run produced: the one place that
//! reads a [`RunResult`] into a [`RunSummary`], so the summary types (`rundir::summary`) know
//! nothing of the launcher.

use crate::summary::{Deadline, LinkSummary, MonitorFigures, ProcessInfo, RunSummary, Verdict};
use launcher::result::RunResult;
use rundir::run::Status;
use runtime::report::{Report, StageReport};
use scenario::{Process, Scenario};
use std::collections::BTreeMap;

/// The link's part of the summary, when the controller was on another host.
fn link_summary(r: &RunResult) -> Option<LinkSummary> {
    match r.reports.get(&Process::Link).map(|v| &v.extra) {
        Some(StageReport::Link(l)) => Some(LinkSummary {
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

/// The summary of a finished run of scenario `s`.
pub fn run_summary(s: &Scenario, r: &RunResult) -> RunSummary {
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
        .filter(|p| p.0 == rundir::run::ReportStatus::Completed)
        .map_or(r.flight.frames, |p| p.1);
    let sim_time_s = frames as f64 * s.base_period_s();
    let budget = s.pipeline.max_misses;
    RunSummary {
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
        deadline: deadline(r, budget, status),
        latency_ns: r.latency.clone(),
        accounting: rundir::accounting::account(&rundir::accounting::Counts {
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
        recording: r.exits.get(&Process::Recorder).map(|exit| {
            crate::recording::recording_summary(exit, r.reports.get(&Process::Recorder))
        }),
        processes: processes(r),
        link: link_summary(r),
        machine: Some(crate::doctor::machine_facts()),
        warnings: warnings(r),
        chain_core: r.chain_core,
        idle_spinners: r.idle_spinners.clone(),
        stale_runs_removed: r.stale_removed,
        leftover_files: r
            .leftovers
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
        file_errors: r.file_errors.clone(),
    }
}

/// The deadline part: misses, the budget, the verdict.
fn deadline(r: &RunResult, budget: u64, status: Status) -> Deadline {
    Deadline {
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

/// The launcher's and the processes' scheduling warnings, deduplicated.
fn warnings(r: &RunResult) -> Vec<String> {
    let mut w: Vec<String> = r
        .reports
        .values()
        .flat_map(|v| v.warnings.iter().cloned())
        .chain(r.launcher_warnings.iter().cloned())
        .collect();
    w.sort();
    w.dedup();
    w
}
