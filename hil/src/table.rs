//! What `hil sim` and `hil run` print: the flight table, the latency table and the verdict.

use crate::summary::{Baseline, FlightFields, RunSummary, SimSummary};
use report::metrics::{SurfaceSet, TrackingSet};
use std::path::Path;

/// Who flew: `nn on` (the built-in law's network mode), `fmu NAME` (a controller FMU in
/// the controller process) or `external NAME`.
pub fn controller_label(f: &FlightFields) -> String {
    match &f.nn {
        Some(n) => format!("nn {}", n.mode.name()),
        None => match (f.controller.kind, &f.controller.name) {
            (scenario::ControllerSlot::Builtin, Some(name)) => format!("fmu {name}"),
            (_, Some(name)) => format!("external {name}"),
            _ => "external".into(),
        },
    }
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.prec$}"))
}

/// The flight table printed by `hil sim` (and reused by `hil run`), with a column per
/// comparison run (`--compare-baseline`: networks off, the null model).
pub fn flight_table(f: &FlightFields, baselines: &[(&str, &Baseline)]) -> String {
    use std::fmt::Write as _;
    // Wide enough for the longest label ("elevator rms command rate [deg/s]").
    const W: usize = 34;
    let mut o = String::new();
    let own = controller_label(f);
    let mut hdr = format!("{:<W$} {own:>12}", "");
    for (name, _) in baselines {
        let _ = write!(hdr, " {name:>12}");
    }
    let _ = writeln!(o, "{}", hdr.trim_end());
    let row = |o: &mut String, name: &str, a: String, rest: Vec<String>| {
        let mut line = format!("{name:<W$} {a:>12}");
        for b in rest {
            let _ = write!(line, " {b:>12}");
        }
        let _ = writeln!(o, "{line}");
    };
    let chans = |t: &TrackingSet| [t.alpha, t.beta, t.phi];
    for (i, ch) in ["alpha", "beta", "phi"].iter().enumerate() {
        let t = chans(&f.tracking)[i];
        let bt: Vec<_> = baselines.iter().map(|b| chans(&b.1.tracking)[i]).collect();
        row(
            &mut o,
            &format!("{ch} rms error pre-damage [deg]"),
            opt(t.rms_pre_deg, 4),
            bt.iter().map(|b| opt(b.rms_pre_deg, 4)).collect(),
        );
        row(
            &mut o,
            &format!("{ch} rms error post-damage [deg]"),
            opt(t.rms_post_deg, 4),
            bt.iter().map(|b| opt(b.rms_post_deg, 4)).collect(),
        );
        row(
            &mut o,
            &format!("{ch} max |error| [deg]"),
            format!("{:.4}", t.max_deg),
            bt.iter().map(|b| format!("{:.4}", b.max_deg)).collect(),
        );
    }
    let surf = |s: &SurfaceSet| [s.elevator, s.aileron, s.rudder];
    let pct = |v: Option<f64>| opt(v.map(|f| 100.0 * f), 2);
    // "LC": a limit cycle (README, "Instruments").
    let osc = |s: &report::metrics::SurfaceUse| {
        let o = s.oscillation;
        format!(
            "{:.1}@{:.1}{}",
            o.amplitude_deg,
            o.frequency_hz,
            if o.limit_cycle { " LC" } else { "" }
        )
    };
    for (i, name) in ["elevator", "aileron", "rudder"].iter().enumerate() {
        let s = surf(&f.surfaces)[i];
        let bs: Vec<_> = baselines.iter().map(|b| surf(&b.1.surfaces)[i]).collect();
        let each = |g: &dyn Fn(&report::metrics::SurfaceUse) -> String| -> Vec<String> {
            bs.iter().map(g).collect()
        };
        row(
            &mut o,
            &format!("{name} max |deflection| [deg]"),
            format!("{:.3}", s.max_abs_deg),
            each(&|b| format!("{:.3}", b.max_abs_deg)),
        );
        row(
            &mut o,
            &format!("{name} at limit [% of time]"),
            format!("{:.2}", 100.0 * s.saturated_fraction),
            each(&|b| format!("{:.2}", 100.0 * b.saturated_fraction)),
        );
        row(
            &mut o,
            &format!("{name} rms command rate [deg/s]"),
            format!("{:.2}", s.rms_rate_deg_s),
            each(&|b| format!("{:.2}", b.rms_rate_deg_s)),
        );
        row(
            &mut o,
            &format!("{name} command rate / rate limit"),
            format!("{:.2}", s.rms_rate_over_limit),
            each(&|b| format!("{:.2}", b.rms_rate_over_limit)),
        );
        row(
            &mut o,
            &format!("{name} at rate limit [% of time]"),
            pct(s.rate_limited_fraction),
            each(&|b| pct(b.rate_limited_fraction)),
        );
        row(
            &mut o,
            &format!("{name} oscillation [deg@Hz]"),
            osc(&s),
            each(&|b| osc(b)),
        );
    }
    if let Some(a) = &f.ame {
        let _ = writeln!(
            o,
            "AME [%]: slow CX {:.1} CY {:.1} CZ {:.1}; fast Cl {:.1} Cm {:.1} Cn {:.1}",
            a.slow.CX, a.slow.CY, a.slow.CZ, a.fast.Cl, a.fast.Cm, a.fast.Cn
        );
    }
    if let Some(n) = &f.nn {
        let _ = writeln!(
            o,
            "NN norms max: W1 {:.4} V1 {:.4} W2 {:.4} V2 {:.4}; held steps {}",
            n.w1_norm_max, n.v1_norm_max, n.w2_norm_max, n.v2_norm_max, n.held_steps
        );
    }
    let l = &f.controller;
    match (l.condition_max_g1, l.condition_max_g2) {
        (Some(g1), Some(g2)) => {
            let _ = writeln!(
                o,
                "law: cond(G1) max {g1:.1}, cond(G2) max {g2:.1}, theta max {} deg",
                opt(l.theta_max_deg, 1)
            );
        }
        _ => {
            let _ = writeln!(
                o,
                "{}: theta max {} deg (tracking against the scenario's reference)",
                controller_label(f),
                opt(l.theta_max_deg, 1)
            );
        }
    }
    if let Some(e) = &l.fast_estimator {
        let _ = writeln!(
            o,
            "fast estimator: effectiveness elevator {:.3} aileron {:.3} rudder {:.3} (of the nominal model's)",
            e.elevator_effectiveness_final,
            e.aileron_effectiveness_final,
            e.rudder_effectiveness_final
        );
    }
    if let Some(n) = f.nn.as_ref().filter(|n| n.enabled) {
        for (name, f) in [("nn1", &n.nn1), ("nn2", &n.nn2)] {
            let _ = writeln!(
                o,
                "{name}: hidden sd over steps {:.3}, across units {:.3}; W change {:.3}, V change {:.2e}; residual R^2 {}, skill vs last step {}",
                f.hidden_sd_steps,
                f.hidden_sd_units,
                f.w_change_rel,
                f.v_change_rel,
                opt(f.residual_r2, 3),
                opt(f.residual_skill, 3)
            );
        }
    }
    o
}

/// The report `hil sim` prints.
pub fn print_sim(sum: &SimSummary, dir: &Path) {
    runtime::say!(
        "hil sim {} ({}): {} frames, {:.3} s simulated in {:.3} s ({:.0}x real time)",
        sum.scenario,
        controller_label(&sum.flight),
        sum.frames,
        sum.sim_time_s,
        sum.wall_time_s,
        sum.realtime_factor
    );
    let compared: Vec<(&str, &Baseline)> = [("nn off", &sum.baseline), ("bias", &sum.bias)]
        .into_iter()
        .filter_map(|(n, b)| b.as_ref().map(|b| (n, b)))
        .collect();
    runtime::say_inline!("{}", flight_table(&sum.flight, &compared));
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
        "hil run {} ({}, {}): {} frames, {:.3} s simulated in {:.3} s ({:.1}x real time)",
        s.scenario,
        s.mode.name(),
        controller_label(&s.flight),
        s.frames,
        s.sim_time_s,
        s.wall_time_s,
        s.realtime_factor
    );
    runtime::say_inline!("{}", flight_table(&s.flight, &[]));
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
            "... {} misses in all; by cause: {}",
            s.deadline.misses,
            s.deadline
                .causes
                .iter()
                .map(|(c, n)| format!("{c} {n}"))
                .collect::<Vec<_>>()
                .join(", ")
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
        (Some(f), _) => match &r.timing_file {
            Some(t) => format!("{f} + {t}"),
            None => f.clone(),
        },
        (None, Some(runtime::ReportStatus::Completed)) => "(live only)".into(),
        (None, _) => format!("FAILED (recorder {})", r.exit),
    };
    runtime::say!("recording {what} ({} rows, {} dropped)", r.rows, r.dropped);
}
