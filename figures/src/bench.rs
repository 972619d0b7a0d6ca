//! Figures of a `hil bench realtime` directory (`bench.json`): the rows' latency
//! histograms at 1 us as OSADL draws them, log count over linear latency. Two views of the
//! same rows: one panel per kind (the machine, the transport, the chain) with every load
//! over it, idle beside loaded; and one panel per load with the three kinds over it, the
//! chain beside the floor under it.

use crate::{PlotError, Written, create_out, write_figure, write_index};
use plot::{Figure, Format, IndexPage, IndexTable, Panel, Scale, Series, Stroke, XAxis};
use rundir::bench::{Bench, Row, RowKind};
use std::path::Path;

/// Whether `dir` holds a bench's results rather than a run.
pub fn is_bench_dir(dir: &Path) -> bool {
    dir.join(Bench::FILE).is_file() && !dir.join("summary.json").exists()
}

/// The latency the figures reach: four times the largest p99 (at least 200 us), not
/// beyond the largest sample. Samples past it are counted in the panels' notes, so one
/// 35 ms stall of the machine under I/O load does not squeeze every histogram into the
/// first pixels.
fn x_limit_us(b: &Bench) -> f64 {
    let p99 = b.rows.iter().map(|r| r.p99_us).fold(0.0, f64::max);
    let max = b.rows.iter().map(|r| r.max_us).fold(0.0, f64::max);
    (4.0 * p99).max(200.0).min(max.max(1.0)).ceil()
}

fn kind_title(k: RowKind) -> &'static str {
    match k {
        RowKind::Cyclictest => "cyclictest: the machine's timer (wake-up latency)",
        RowKind::Ring => "ring: the bare iceoryx2 transport (turnaround)",
        RowKind::Chain => "chain: the process set with its models (turnaround)",
    }
}

/// The row's histogram up to `limit_us` as a line and as points (an isolated bucket of
/// the tail has no neighbour to join), and what lies beyond.
fn series(r: &Row, label: String, color: usize, limit_us: f64) -> (Vec<Series>, u64) {
    let (mut x, mut y, mut beyond) = (Vec::new(), Vec::new(), 0u64);
    let mut prev: Option<u64> = None;
    for &[us, n] in &r.histogram_us {
        if us as f64 > limit_us {
            beyond += n;
            continue;
        }
        // A gap of empty microseconds breaks the line (zero has no place on a log axis).
        if prev.is_some_and(|p| us > p + 1) {
            x.push(us as f64 - 0.5);
            y.push(f64::NAN);
        }
        x.push(us as f64);
        y.push(n as f64);
        prev = Some(us);
    }
    let line = Series {
        label: Some(label),
        x: x.clone(),
        y: y.clone(),
        color: Some(color),
        stroke: Stroke::Solid,
        width: 1,
    };
    let dots = Series {
        label: None,
        x,
        y,
        color: Some(color),
        stroke: Stroke::Points,
        width: 2,
    };
    (vec![line, dots], beyond)
}

fn note(beyond: &[(String, u64, f64)], limit_us: f64) -> Option<String> {
    let parts: Vec<String> = beyond
        .iter()
        .filter(|(_, n, _)| *n > 0)
        .map(|(who, n, max)| format!("{who}: {n} (max {max:.0} us)"))
        .collect();
    (!parts.is_empty()).then(|| format!("beyond {limit_us:.0} us: {}", parts.join("; ")))
}

fn panel(title: String) -> Panel {
    Panel {
        title,
        y_label: "samples".into(),
        y_scale: Scale::Log,
        ..Panel::default()
    }
}

/// One panel per kind, the loads over it.
pub fn by_kind(b: &Bench) -> Figure {
    let limit = x_limit_us(b);
    let loads = b.loads();
    let mut f = Figure::new(
        format!("Latency histograms, idle and loaded: {}", short(b)),
        XAxis::Linear("latency [us]".into()),
    );
    f.panel_height_px = 260;
    for k in RowKind::ALL {
        let mut p = panel(kind_title(k).into());
        let mut beyond = Vec::new();
        for (li, l) in loads.iter().enumerate() {
            if let Some(r) = b.row(l, k) {
                let (s, n) = series(r, (*l).to_string(), li, limit);
                p.series.extend(s);
                beyond.push(((*l).to_string(), n, r.max_us));
            }
        }
        p.note = note(&beyond, limit);
        if !p.series.is_empty() {
            f.panels.push(p);
        }
    }
    f
}

/// One panel per load, the three kinds over it.
pub fn by_load(b: &Bench) -> Figure {
    let limit = x_limit_us(b);
    let mut f = Figure::new(
        format!("The chain over the machine and the transport: {}", short(b)),
        XAxis::Linear("latency [us]".into()),
    );
    f.panel_height_px = 260;
    for l in b.loads() {
        let mut p = panel(format!("load: {l}"));
        let mut beyond = Vec::new();
        for (ki, k) in RowKind::ALL.into_iter().enumerate() {
            if let Some(r) = b.row(l, k) {
                let (s, n) = series(r, k.name().to_string(), ki, limit);
                p.series.extend(s);
                beyond.push((k.name().to_string(), n, r.max_us));
            }
        }
        p.note = note(&beyond, limit);
        f.panels.push(p);
    }
    f
}

/// What ran, for a figure's title.
fn short(b: &Bench) -> String {
    format!(
        "{} at {} Hz, {} s per row, {} CPUs",
        b.scenario, b.rate_hz, b.seconds, b.machine.cpus
    )
}

/// What ran and where, for the page.
fn what(b: &Bench) -> String {
    format!(
        "{} at {} Hz, {} s per row, {} ({} CPUs, kernel {}, {})",
        b.scenario,
        b.rate_hz,
        b.seconds,
        b.machine.cpu_model,
        b.machine.cpus,
        b.machine.kernel,
        b.machine.preemption
    )
}

fn table(b: &Bench) -> IndexTable {
    let f = |v: f64| format!("{v:.1}");
    IndexTable {
        title: "Rows [us]".into(),
        header: [
            "load",
            "row",
            "p50",
            "p99",
            "p99.9",
            "max",
            "misses / 1e4",
            "samples",
            "master wake-up p99",
            "status",
        ]
        .map(String::from)
        .to_vec(),
        rows: b
            .rows
            .iter()
            .map(|r| {
                vec![
                    r.load.clone(),
                    r.kind.name().into(),
                    f(r.p50_us),
                    f(r.p99_us),
                    f(r.p999_us),
                    f(r.max_us),
                    format!("{:.2}", r.misses_per_10k),
                    r.samples.to_string(),
                    r.wake_late_p99_us.map_or_else(|| "-".into(), f),
                    r.status.clone().unwrap_or_default(),
                ]
            })
            .collect(),
    }
}

/// Read `dir/bench.json` and draw its figures into `out` (`histograms`, `loads`, and
/// `index.html` with the rows).
pub fn plot_bench(dir: &Path, out: &Path, formats: &[Format]) -> Result<Written, PlotError> {
    let b = Bench::read(dir).map_err(|e| crate::LoadError::Parse {
        path: dir.join(Bench::FILE),
        what: e.to_string(),
    })?;
    create_out(out)?;
    let mut written = Written::default();
    let mut figures = Vec::new();
    for (name, caption, fig) in [
        (
            "histograms",
            "Each row's histogram, idle beside loaded",
            by_kind(&b),
        ),
        ("loads", "Per load: the chain over the floor", by_load(&b)),
    ] {
        if let Some(f) = write_figure(&fig, name, caption, out, formats, &mut written.files)? {
            figures.push(f);
        }
    }
    let page = IndexPage {
        title: "hil bench realtime".into(),
        lines: vec![what(&b)],
        tables: vec![table(&b)],
        figures,
    };
    write_index(&page, out, written)
}
