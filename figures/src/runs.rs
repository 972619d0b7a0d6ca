//! The figures of runs: what each shows, built from [`RunData`] as [`plot::Figure`]s.

use crate::load::{RunData, Summary};
use plot::{Figure, HLine, Panel, Scale, Series, Stroke, XAxis};
use rundir::trajectory::{BodyRate, Channel, Column, Surface, Weights};

const RAD_TO_DEG: f64 = 180.0 / std::f64::consts::PI;

fn time(x_label: &str) -> XAxis {
    XAxis::Linear(x_label.into())
}

fn col(r: &RunData, c: Column) -> &[f64] {
    r.trajectory.get(c).unwrap_or(&[])
}

fn deg(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| x * RAD_TO_DEG).collect()
}

fn line(label: Option<String>, x: &[f64], y: Vec<f64>, color: Option<usize>) -> Series {
    Series {
        label,
        x: x.to_vec(),
        y,
        color,
        stroke: Stroke::Solid,
        width: 2,
    }
}

/// The damage events of the main run, as marks: `elevator 50%, aileron 70%`.
fn damage_marks(r: &RunData) -> Vec<(f64, String)> {
    r.scenario
        .damage
        .iter()
        .map(|d| {
            let parts: Vec<String> = [
                ("elevator", d.elevator),
                ("aileron", d.aileron),
                ("rudder", d.rudder),
            ]
            .iter()
            .filter_map(|(n, f)| f.map(|f| format!("{n} {:.0}%", f * 100.0)))
            .collect();
            (d.at_s, format!("damage: {}", parts.join(", ")))
        })
        .collect()
}

/// The title line of a figure: what ran.
fn what(r: &RunData) -> String {
    let status = match &r.summary {
        Summary::Run(s) if s.status != rundir::run::Status::Completed => {
            format!(", aborted at {:.3} s", end_s(r))
        }
        Summary::Sim(s) if s.diverged => format!(", diverged at {:.3} s", end_s(r)),
        _ => String::new(),
    };
    format!(
        "{} ({}, {}{status})",
        r.scenario.name,
        r.summary.mode().name(),
        controller_name(r)
    )
}

/// A run in a legend: its directory, and what flew when runs are compared.
fn legend(r: &RunData, runs: usize) -> String {
    if runs > 1 {
        format!("{} ({})", r.label, controller_name(r))
    } else {
        r.label.clone()
    }
}

/// Time of the last row [s].
fn end_s(r: &RunData) -> f64 {
    col(r, Column::TimeS).last().copied().unwrap_or(0.0)
}

fn controller_name(r: &RunData) -> String {
    let c = &r.summary.flight().controller;
    if let Some(n) = &c.name {
        return match c.kind {
            scenario::ControllerSlot::Builtin => format!("FMU {n}"),
            _ => n.clone(),
        };
    }
    let nn = r.scenario.controller.nn.name();
    match c.kind {
        scenario::ControllerSlot::Builtin => format!("Shin & Kim, networks {nn}"),
        scenario::ControllerSlot::External => "external controller".into(),
        scenario::ControllerSlot::Remote => "remote controller".into(),
    }
}

/// The seed's Fig. 2a: alpha, beta and phi with the commands and filtered references.
pub fn tracking(runs: &[RunData]) -> Figure {
    let main = &runs[0];
    let mut f = Figure::new(format!("Tracking: {}", what(main)), time("time [s]"));
    f.v_marks = damage_marks(main);
    let trim_alpha_deg = main
        .scenario
        .trim()
        .map_or(0.0, |t| t.state[f16_model::idx::ALPHA_RAD] * RAD_TO_DEG);
    let channels = [
        (
            "alpha",
            "angle of attack",
            scenario::Channel::Alpha,
            trim_alpha_deg,
        ),
        ("beta", "sideslip", scenario::Channel::Beta, 0.0),
        ("phi", "bank angle", scenario::Channel::Phi, 0.0),
    ];
    for (name, title, channel, trim) in channels {
        let mut p = Panel {
            title: title.into(),
            y_label: format!("{name} [deg]"),
            ..Panel::default()
        };
        let t = col(main, Column::TimeS);
        let command: Vec<f64> = t
            .iter()
            .map(|t| main.scenario.command_deg(channel, *t, trim))
            .collect();
        p.series.push(Series {
            label: Some("command".into()),
            color: Some(7),
            width: 1,
            ..line(None, t, command, None)
        });
        p.series.push(Series {
            label: Some("filtered reference".into()),
            stroke: Stroke::Dashed,
            width: 2,
            ..line(None, t, deg(col(main, Column::Reference(channel))), None)
        });
        for (i, r) in runs.iter().enumerate() {
            p.series.push(line(
                Some(legend(r, runs.len())),
                col(r, Column::TimeS),
                deg(col(r, Column::angle(channel))),
                Some(i),
            ));
        }
        f.panels.push(p);
    }
    f
}

/// The seed's Fig. 2b: commanded and actual surfaces with their position limits.
pub fn surfaces(runs: &[RunData]) -> Figure {
    let main = &runs[0];
    let mut f = Figure::new(
        format!("Control surfaces: {}", what(main)),
        time("time [s]"),
    );
    f.v_marks = damage_marks(main);
    let limits = f16_model::CONTROL_LIMITS.range;
    let use_of = {
        let s = &main.summary.flight().surfaces;
        [s.elevator, s.aileron, s.rudder]
    };
    for (k, surface) in Surface::ALL.into_iter().enumerate() {
        let name = surface.name();
        let (lo, hi) = limits[k + 1];
        // The main run's instruments in the title (README, "Instruments").
        let u = use_of[k];
        let o = u.oscillation;
        let rate = u
            .rate_limited_fraction
            .map(|f| format!("at its rate limit {:.0} % of the time, ", 100.0 * f))
            .unwrap_or_default();
        let title = format!(
            "{name}: {rate}command rate {:.1}x the rate limit, oscillation {:.1} deg at {:.1} Hz{}",
            u.rms_rate_over_limit,
            o.amplitude_deg,
            o.frequency_hz,
            if o.limit_cycle { " (LIMIT CYCLE)" } else { "" }
        );
        let mut p = Panel {
            title,
            y_label: format!("{name} [deg]"),
            h_lines: vec![
                HLine {
                    y: hi,
                    label: Some(format!("limit {lo:+} / {hi:+} deg")),
                },
                HLine { y: lo, label: None },
            ],
            ..Panel::default()
        };
        for (i, r) in runs.iter().enumerate() {
            let t = col(r, Column::TimeS);
            let who = if runs.len() > 1 {
                format!("{}: ", legend(r, runs.len()))
            } else {
                String::new()
            };
            p.series.push(line(
                Some(format!("{who}actual")),
                t,
                col(r, Column::Position(surface)).to_vec(),
                Some(i),
            ));
            // The command on top, thin: where it leaves the actual line, the actuator lags
            // or a limit clips.
            p.series.push(Series {
                label: Some(format!("{who}commanded (thin)")),
                width: 1,
                color: (runs.len() > 1).then_some(i),
                ..line(None, t, col(r, Column::Command(surface)).to_vec(), None)
            });
        }
        f.panels.push(p);
    }
    f
}

/// The networks: weight norms and prediction errors of the main run, `None` when its
/// networks did not run (networks off, or an external controller).
pub fn nn(runs: &[RunData]) -> Option<Figure> {
    let main = &runs[0];
    let flight = main.summary.flight();
    let norms = col(main, Column::Norm(Weights::V1));
    if !flight.nn.is_some_and(|n| n.enabled) || norms.iter().all(|v| *v == 0.0) {
        return None;
    }
    let mut f = Figure::new(format!("Networks: {}", what(main)), time("time [s]"));
    f.v_marks = damage_marks(main);
    let t = col(main, Column::TimeS);
    let mut p = Panel {
        title: "weight norms (Frobenius)".into(),
        y_label: "norm".into(),
        y_scale: Scale::Log,
        ..Panel::default()
    };
    for (i, w) in Weights::ALL.into_iter().enumerate() {
        let label = format!("|{}|", w.name().to_uppercase());
        p.series.push(line(
            Some(label),
            t,
            col(main, Column::Norm(w)).to_vec(),
            Some(i),
        ));
    }
    f.panels.push(p);
    for (title, unit, names) in [
        (
            "network 1: prediction error of the slow state, eps1",
            "eps1 [deg]",
            [
                (Column::Eps1(Channel::Alpha), "alpha"),
                (Column::Eps1(Channel::Beta), "beta"),
                (Column::Eps1(Channel::Phi), "phi"),
            ],
        ),
        (
            "network 2: prediction error of the fast state, eps2",
            "eps2 [deg/s]",
            [
                (Column::Eps2(BodyRate::P), "p"),
                (Column::Eps2(BodyRate::Q), "q"),
                (Column::Eps2(BodyRate::R), "r"),
            ],
        ),
    ] {
        let mut p = Panel {
            title: title.into(),
            y_label: unit.into(),
            ..Panel::default()
        };
        for (i, (c, l)) in names.iter().enumerate() {
            p.series
                .push(line(Some(l.to_string()), t, deg(col(main, *c)), Some(i)));
        }
        f.panels.push(p);
    }
    Some(f)
}

/// The quantiles HdrHistogram's percentile plot samples a distribution at: 10 points a
/// decade of "nines", up to the largest value.
fn percentile_curve(h: &latency::Histogram<u64>) -> (Vec<f64>, Vec<f64>) {
    let (mut q, mut v) = (Vec::new(), Vec::new());
    if h.is_empty() {
        return (q, v);
    }
    let total = h.len() as f64;
    // Up to the quantile of the last sample: 1 - 1/n.
    let top = (total.log10()).max(1.0);
    let steps = (top * 20.0).ceil() as usize;
    for s in 0..=steps {
        let x = top * s as f64 / steps as f64;
        let quantile = (1.0 - 10f64.powf(-x)).min(1.0 - 0.5 / total);
        q.push(quantile);
        v.push(h.value_at_quantile(quantile) as f64 / 1e3);
    }
    (q, v)
}

fn is_hop(name: &str) -> bool {
    name.starts_with("hop_") || name.starts_with("link_") || name == "turnaround"
}

/// The latency report of `hil run`s: distributions, p99 per second, misses by cause.
/// `None` when no run has latency logs (`hil sim` is not timed).
pub fn latency(runs: &[RunData]) -> Option<Figure> {
    if runs.iter().all(|r| r.latency.is_empty()) {
        return None;
    }
    let main = runs
        .iter()
        .find(|r| !r.latency.is_empty())
        .unwrap_or(&runs[0]);
    let mut f = Figure::new(format!("Latency: {}", what(main)), time("time [s]"));
    f.panel_height_px = 300;
    let names: Vec<&str> = latency::MEASUREMENTS.iter().map(|(n, _)| *n).collect();
    let colour_of = |n: &str| names.iter().position(|m| *m == n);
    let whole = |iv: &[latency::LoggedInterval]| {
        let mut h = latency::histogram();
        for i in iv {
            // Same bounds on both sides (the one constructor), so adding cannot fail.
            let _ = h.add(&i.histogram);
        }
        h
    };
    for (title, pick) in [
        ("distribution: hops and round trip", true),
        ("distribution: compute and plant wake-up", false),
    ] {
        let mut p = Panel {
            title: title.into(),
            y_label: "latency [us]".into(),
            y_scale: Scale::Log,
            x_axis: Some(XAxis::Percentile),
            ..Panel::default()
        };
        for (ri, r) in runs.iter().enumerate() {
            for (name, iv) in r.latency.iter().filter(|(n, _)| is_hop(n) == pick) {
                let (q, v) = percentile_curve(&whole(iv));
                let label = if runs.len() > 1 {
                    format!("{name} ({})", r.label)
                } else {
                    name.clone()
                };
                p.series.push(Series {
                    label: Some(label),
                    x: q,
                    y: v,
                    color: colour_of(name),
                    stroke: if ri == 0 {
                        Stroke::Solid
                    } else {
                        Stroke::Dashed
                    },
                    width: 2,
                });
            }
        }
        f.panels.push(p);
    }
    let mut p = Panel {
        title: "p99 per second".into(),
        y_label: "p99 [us]".into(),
        y_scale: Scale::Log,
        ..Panel::default()
    };
    for (ri, r) in runs.iter().enumerate() {
        for (name, iv) in &r.latency {
            let x: Vec<f64> = iv.iter().map(|i| i.start_s + i.duration_s / 2.0).collect();
            let y: Vec<f64> = iv
                .iter()
                .map(|i| i.histogram.value_at_quantile(0.99) as f64 / 1e3)
                .collect();
            p.series.push(Series {
                label: None,
                x,
                y,
                color: colour_of(name),
                stroke: if ri == 0 {
                    Stroke::Solid
                } else {
                    Stroke::Dashed
                },
                width: 2,
            });
        }
    }
    p.note = Some("colours as above".into());
    f.panels.push(p);
    if let Summary::Run(s) = &main.summary
        && s.mode == rundir::summary::RunMode::Realtime
    {
        let d = &s.deadline;
        let causes: Vec<rundir::summary::MissCause> = d.causes.keys().copied().collect();
        let dt = 1.0 / main.scenario.rates.base_rate_hz;
        let mut p = Panel {
            title: format!(
                "deadline misses of {}: {} in all (budget {}), by cause",
                main.label, d.misses, d.budget
            ),
            y_label: "cause".into(),
            categories: causes.iter().map(|c| c.to_string()).collect(),
            ..Panel::default()
        };
        for (ci, cause) in causes.iter().enumerate() {
            let (x, y): (Vec<f64>, Vec<f64>) = d
                .miss_list
                .iter()
                .filter(|m| m.cause == *cause)
                .map(|m| (m.frame as f64 * dt, ci as f64))
                .unzip();
            p.series.push(Series {
                label: Some(format!("{cause}: {}", d.causes[cause])),
                x,
                y,
                // A measurement's colour when the cause is one (plant_woke_late: the
                // wake-up's), so the timeline reads against the distributions.
                color: colour_of(cause.name())
                    .or(colour_of(
                        if *cause == rundir::summary::MissCause::PlantWokeLate {
                            "wake_late_plant"
                        } else {
                            ""
                        },
                    ))
                    .or(Some(ci)),
                stroke: Stroke::Points,
                width: 1,
            });
        }
        // Keep the timeline on the run's time axis even with no miss.
        p.series.push(Series {
            x: vec![0.0, main.trajectory.rows() as f64 * dt],
            y: vec![f64::NAN, f64::NAN],
            ..Series::default()
        });
        let listed = d.miss_list.len() as u64;
        p.note = Some(if d.misses == 0 {
            "no deadline missed".into()
        } else if listed < d.misses {
            format!(
                "the first {listed} of {} misses (summary.json lists that many)",
                d.misses
            )
        } else {
            String::new()
        })
        .filter(|n: &String| !n.is_empty());
        f.panels.push(p);
    }
    Some(f)
}
