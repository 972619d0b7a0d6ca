//! What `hil sim` and `hil run` print: the flight table, the latency table and the verdict.

use crate::summary::{Baseline, FlightFields, RunSummary, SimSummary};
use report::metrics::{SurfaceSet, TrackingSet};
use std::path::Path;

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.prec$}"))
}

/// The flight table printed by `hil sim` (and reused by `hil run`).
pub fn flight_table(f: &FlightFields, baseline: Option<&Baseline>) -> String {
    use std::fmt::Write as _;
    // Wide enough for the longest label ("elevator rms command rate [deg/s]").
    const W: usize = 34;
    let mut o = String::new();
    let hdr = if baseline.is_some() {
        format!("{:<W$} {:>12} {:>12}", "", "nn", "baseline")
    } else {
        format!(
            "{:<W$} {:>12}",
            "",
            if f.nn.enabled { "nn on" } else { "nn off" }
        )
    };
    let _ = writeln!(o, "{hdr}");
    let row = |o: &mut String, name: &str, a: String, b: Option<String>| {
        let _ = match b {
            Some(b) => writeln!(o, "{name:<W$} {a:>12} {b:>12}"),
            None => writeln!(o, "{name:<W$} {a:>12}"),
        };
    };
    let chans = |t: &TrackingSet| [t.alpha, t.beta, t.phi];
    for (i, ch) in ["alpha", "beta", "phi"].iter().enumerate() {
        let t = chans(&f.tracking)[i];
        let bt = baseline.map(|b| chans(&b.tracking)[i]);
        row(
            &mut o,
            &format!("{ch} rms error pre-damage [deg]"),
            opt(t.rms_pre_deg, 4),
            bt.map(|b| opt(b.rms_pre_deg, 4)),
        );
        row(
            &mut o,
            &format!("{ch} rms error post-damage [deg]"),
            opt(t.rms_post_deg, 4),
            bt.map(|b| opt(b.rms_post_deg, 4)),
        );
        row(
            &mut o,
            &format!("{ch} max |error| [deg]"),
            format!("{:.4}", t.max_deg),
            bt.map(|b| format!("{:.4}", b.max_deg)),
        );
    }
    let surf = |s: &SurfaceSet| [s.elevator, s.aileron, s.rudder];
    for (i, name) in ["elevator", "aileron", "rudder"].iter().enumerate() {
        let s = surf(&f.surfaces)[i];
        let bs = baseline.map(|b| surf(&b.surfaces)[i]);
        row(
            &mut o,
            &format!("{name} max |deflection| [deg]"),
            format!("{:.3}", s.max_abs_deg),
            bs.map(|b| format!("{:.3}", b.max_abs_deg)),
        );
        row(
            &mut o,
            &format!("{name} at limit [% of time]"),
            format!("{:.2}", 100.0 * s.saturated_fraction),
            bs.map(|b| format!("{:.2}", 100.0 * b.saturated_fraction)),
        );
        row(
            &mut o,
            &format!("{name} rms command rate [deg/s]"),
            format!("{:.2}", s.rms_rate_deg_s),
            bs.map(|b| format!("{:.2}", b.rms_rate_deg_s)),
        );
    }
    let a = &f.ame;
    let _ = writeln!(
        o,
        "AME [%]: slow CX {:.1} CY {:.1} CZ {:.1}; fast Cl {:.1} Cm {:.1} Cn {:.1}",
        a.slow.CX, a.slow.CY, a.slow.CZ, a.fast.Cl, a.fast.Cm, a.fast.Cn
    );
    let n = &f.nn;
    let _ = writeln!(
        o,
        "NN norms max: W1 {:.4} V1 {:.4} W2 {:.4} V2 {:.4}; held steps {}",
        n.w1_norm_max, n.v1_norm_max, n.w2_norm_max, n.v2_norm_max, n.held_steps
    );
    let l = &f.controller;
    let _ = writeln!(
        o,
        "law: cond(G1) max {:.1}, cond(G2) max {:.1}, theta max {} deg",
        l.condition_max_g1,
        l.condition_max_g2,
        opt(l.theta_max_deg, 1)
    );
    if let Some(e) = &l.fast_estimator {
        let _ = writeln!(
            o,
            "fast estimator: effectiveness elevator {:.3} aileron {:.3} rudder {:.3} (of the nominal model's)",
            e.elevator_effectiveness_final,
            e.aileron_effectiveness_final,
            e.rudder_effectiveness_final
        );
    }
    if n.enabled {
        for (name, f) in [("nn1", &n.nn1), ("nn2", &n.nn2)] {
            let _ = writeln!(
                o,
                "{name}: hidden sd over steps {:.3}, across units {:.3}; W change {:.3}, V change {:.2e}; residual R^2 {}",
                f.hidden_sd_steps,
                f.hidden_sd_units,
                f.w_change_rel,
                f.v_change_rel,
                opt(f.residual_r2, 3)
            );
        }
    }
    o
}

/// The report `hil sim` prints.
pub fn print_sim(sum: &SimSummary, dir: &Path) {
    runtime::say!(
        "hil sim {} (nn {}): {} frames, {:.3} s simulated in {:.3} s ({:.0}x real time)",
        sum.scenario,
        if sum.flight.nn.enabled { "on" } else { "off" },
        sum.frames,
        sum.sim_time_s,
        sum.wall_time_s,
        sum.realtime_factor
    );
    runtime::say_inline!("{}", flight_table(&sum.flight, sum.baseline.as_ref()));
    if let Some(i) = &sum.improvement {
        runtime::say!(
            "improvement (baseline rms post / nn rms post): alpha {} beta {} phi {}",
            opt(i.alpha, 2),
            opt(i.beta, 2),
            opt(i.phi, 2)
        );
    }
    if let Some(r) = &sum.diverged_reason {
        runtime::say!(
            "DIVERGED at t = {:.3} s: {r}",
            sum.diverged_at_s.unwrap_or(f64::NAN)
        );
    }
    runtime::say!("trajectory_digest {}", sum.trajectory_digest);
    if let Some(r) = &sum.recording {
        print_recording(r);
    }
    runtime::say!("wrote {}", dir.display());
}

/// The report `hil run` prints; its last line is the verdict.
pub fn print_run(s: &RunSummary, dir: &Path) {
    runtime::say!(
        "hil run {} ({}, nn {}): {} frames, {:.3} s simulated in {:.3} s ({:.1}x real time)",
        s.scenario,
        s.mode.name(),
        if s.flight.nn.enabled { "on" } else { "off" },
        s.frames,
        s.sim_time_s,
        s.wall_time_s,
        s.realtime_factor
    );
    runtime::say_inline!("{}", flight_table(&s.flight, None));
    runtime::say_inline!("{}", latency::table(&s.latency_ns));
    if let Some(l) = &s.link {
        runtime::say!(
            "link {}{}: controller host {}, {} sent, {} received, {} missing",
            l.endpoint,
            if l.tls { " (TLS)" } else { "" },
            l.peer.as_deref().unwrap_or("(unknown)"),
            l.sent,
            l.received,
            l.gaps
        );
    }
    for w in &s.warnings {
        runtime::say!("warning: {w}");
    }
    if let Some(rec) = &s.recording {
        print_recording(rec);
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
        match s.status {
            crate::launcher::Status::Completed => "completed",
            crate::launcher::Status::Aborted => "aborted",
        },
        s.reason
            .as_ref()
            .map(|r| format!(" ({r})"))
            .unwrap_or_default(),
        s.deadline.misses,
        s.deadline.budget,
        s.deadline.late_discarded,
        match s.deadline.verdict {
            crate::summary::Verdict::Pass => "PASS",
            crate::summary::Verdict::Fail => "FAIL",
        }
    );
}

/// The recording's line: its file (none when it only streamed), or that it failed.
fn print_recording(r: &crate::recording::RecordingSummary) {
    let what = match (&r.file, r.status) {
        (Some(f), _) => f.clone(),
        (None, Some(runtime::ReportStatus::Completed)) => "(live only)".into(),
        (None, _) => format!("FAILED (recorder {})", r.exit),
    };
    runtime::say!("recording {what} ({} rows, {} dropped)", r.rows, r.dropped);
}
