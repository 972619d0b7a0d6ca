//! `hil plot`: a run directory (and others to compare) in, figure files and one
//! self-contained `index.html` out. Reading runs is here; drawing is the `plot` crate's.
#![warn(missing_docs)]

pub mod bench;
pub mod campaign;
pub mod load;
pub mod runs;

pub use load::{LoadError, RunData, Summary};

use plot::{Figure, Format, IndexPage, IndexTable};
use std::path::{Path, PathBuf};

/// Why `hil plot` failed.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A run directory could not be read (bad input: exit code 2).
    #[error(transparent)]
    Load(#[from] LoadError),
    /// A campaign directory cannot be mapped as asked (bad input: exit code 2).
    #[error(transparent)]
    Map(#[from] campaign::MapError),
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Render(#[from] plot::RenderError),
    /// The output directory or `index.html` could not be written.
    #[error("{path}: {source}")]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
}

/// What `plot_runs` wrote.
#[derive(Debug, Clone, Default)]
pub struct Written {
    /// Every file, `index.html` last.
    pub files: Vec<PathBuf>,
    /// Figures left out, and why (`nn: the networks did not run`).
    pub skipped: Vec<String>,
}

/// Read `main` and `compare`, draw every figure into `out` in each of `formats`, and
/// write `out/index.html`.
pub fn plot_runs(
    main: &Path,
    compare: &[PathBuf],
    out: &Path,
    formats: &[Format],
) -> Result<Written, PlotError> {
    let mut runs = vec![RunData::load(main)?];
    for c in compare {
        runs.push(RunData::load(c)?);
    }
    create_out(out)?;
    let mut written = Written::default();
    let mut page_figures = Vec::new();
    let mut figures: Vec<(&str, &str, Option<Figure>)> = vec![
        (
            "tracking",
            "Tracking (the seed's Fig. 2a)",
            Some(runs::tracking(&runs)),
        ),
        (
            "surfaces",
            "Control surfaces (Fig. 2b)",
            Some(runs::surfaces(&runs)),
        ),
        ("nn", "Networks", runs::nn(&runs)),
        ("latency", "Latency", runs::latency(&runs)),
    ];
    for (name, caption, fig) in figures.iter_mut() {
        let Some(fig) = fig.take() else {
            written.skipped.push(match *name {
                "nn" => "nn: the networks did not run in the first run".to_string(),
                _ => format!("{name}: no latency logs (hil sim is not timed)"),
            });
            continue;
        };
        if let Some(f) = write_figure(&fig, name, caption, out, formats, &mut written.files)? {
            page_figures.push(f);
        }
    }
    let page = IndexPage {
        title: format!("hil run report: {}", runs[0].label),
        lines: runs
            .iter()
            .map(|r| {
                format!(
                    "{}: scenario {}, {}, {} frames, digest {}",
                    r.label,
                    r.scenario.name,
                    r.summary.mode().name(),
                    r.trajectory.rows(),
                    digest(&r.summary)
                )
            })
            .collect(),
        tables: tables(&runs),
        figures: page_figures,
    };
    write_index(&page, out, written)
}

/// One of the seed's figures with one actuator set: the runs it overlays.
pub struct SeedFigure {
    /// `scenario` (its own actuators), `f16_act`: the file names' suffix.
    pub variant: &'static str,
    /// The seed's figure number (2 .. 5).
    pub number: u32,
    /// What the seed overlays in it (`Cases I, II and III`).
    pub what: &'static str,
    /// The actuators flown (`ideal actuators`).
    pub actuators: String,
    /// The runs, labelled as the seed labels them (`Case I`).
    pub runs: Vec<RunData>,
}

/// Draw each seed figure as the seed lays it out, (a) alpha, beta and phi with the
/// reference and (b) the surfaces, into `out/fig<n>a_<variant>` and `fig<n>b_<variant>`,
/// and one `out/index.html` with every run's figures in a table.
pub fn plot_seed(
    figs: &[SeedFigure],
    out: &Path,
    formats: &[Format],
) -> Result<Written, PlotError> {
    create_out(out)?;
    let mut written = Written::default();
    let mut page_figures = Vec::new();
    for f in figs {
        let parts = [
            ("a", "alpha, beta, phi", runs::tracking(&f.runs)),
            ("b", "the surfaces", runs::surfaces(&f.runs)),
        ];
        for (part, shows, mut fig) in parts {
            fig.title = format!(
                "Fig. {}{part}, {}: {shows}; {}",
                f.number, f.what, f.actuators
            );
            let caption = fig.title.clone();
            let name = format!("fig{}{part}_{}", f.number, f.variant);
            if let Some(x) = write_figure(&fig, &name, &caption, out, formats, &mut written.files)?
            {
                page_figures.push(x);
            }
        }
    }
    let runs: Vec<RunData> = figs.iter().flat_map(|f| f.runs.iter().cloned()).collect();
    let page = IndexPage {
        title: "The seed's figures, with ideal and with the F-16's actuators".into(),
        lines: runs
            .iter()
            .map(|r| {
                format!(
                    "{}: scenario {}, {} frames, digest {}",
                    r.label,
                    r.scenario.name,
                    r.trajectory.rows(),
                    digest(&r.summary)
                )
            })
            .collect(),
        tables: tables(&runs),
        figures: page_figures,
    };
    write_index(&page, out, written)
}

/// Create the output directory `out` (and its parents).
pub(crate) fn create_out(out: &Path) -> Result<(), PlotError> {
    std::fs::create_dir_all(out).map_err(|source| PlotError::Write {
        path: out.to_path_buf(),
        source,
    })
}

/// Write `page` as `out/index.html`, the last of the files written.
fn write_index(page: &IndexPage, out: &Path, mut written: Written) -> Result<Written, PlotError> {
    let index = out.join("index.html");
    std::fs::write(&index, plot::index_html(page)).map_err(|source| PlotError::Write {
        path: index.clone(),
        source,
    })?;
    written.files.push(index);
    Ok(written)
}

/// Draw `d` as `out/NAME.EXT` in each format (adding the files to `files`); the page's
/// copy `(caption, file name, bytes)`: the PNG when there is one (smaller than a dense
/// SVG), else the SVG.
pub(crate) fn write_figure<D: plot::Drawing>(
    d: &D,
    name: &str,
    caption: &str,
    out: &Path,
    formats: &[Format],
    files: &mut Vec<PathBuf>,
) -> Result<Option<(String, String, Vec<u8>)>, PlotError> {
    let mut inline = None;
    for format in formats {
        let path = out.join(format!("{name}.{}", format.extension()));
        plot::render(d, &path, *format)?;
        if inline.is_none() || *format == Format::Png {
            inline = Some(path.clone());
        }
        files.push(path);
    }
    let Some(p) = inline else { return Ok(None) };
    let bytes = std::fs::read(&p).map_err(|source| PlotError::Write {
        path: p.clone(),
        source,
    })?;
    let file = p
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(Some((caption.to_string(), file, bytes)))
}

fn digest(s: &Summary) -> String {
    let d = match s {
        Summary::Sim(s) => &s.trajectory_digest,
        Summary::Run(s) => &s.trajectory_digest,
    };
    d.chars().take(16).collect()
}

fn num(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

/// The summary tables of the page: tracking, surfaces, deadline and latency.
fn tables(runs: &[RunData]) -> Vec<IndexTable> {
    let mut tracking = IndexTable {
        title: "Tracking error [deg]".into(),
        header: [
            "run",
            "channel",
            "rms before damage",
            "rms after damage",
            "max",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut surfaces = IndexTable {
        title: "Surfaces".into(),
        header: [
            "run",
            "surface",
            "max |deg|",
            "rms [deg]",
            "at limit [%]",
            "rms rate [deg/s]",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut deadline = IndexTable {
        title: "Deadline".into(),
        header: ["run", "status", "misses", "budget", "verdict", "causes"]
            .map(String::from)
            .to_vec(),
        rows: Vec::new(),
    };
    let mut lat = IndexTable {
        title: "Latency [us]".into(),
        header: ["run", "measurement", "p50", "p99", "p99.9", "max", "count"]
            .map(String::from)
            .to_vec(),
        rows: Vec::new(),
    };
    for r in runs {
        let f = r.summary.flight();
        for (n, t) in [
            ("alpha", &f.tracking.alpha),
            ("beta", &f.tracking.beta),
            ("phi", &f.tracking.phi),
        ] {
            tracking.rows.push(vec![
                r.label.clone(),
                n.into(),
                num(t.rms_pre_deg, 4),
                num(t.rms_post_deg, 4),
                num(Some(t.max_deg), 3),
            ]);
        }
        for (n, s) in [
            ("elevator", &f.surfaces.elevator),
            ("aileron", &f.surfaces.aileron),
            ("rudder", &f.surfaces.rudder),
        ] {
            surfaces.rows.push(vec![
                r.label.clone(),
                n.into(),
                num(Some(s.max_abs_deg), 2),
                num(Some(s.rms_deg), 2),
                num(Some(100.0 * s.saturated_fraction), 1),
                num(Some(s.rms_rate_deg_s), 1),
            ]);
        }
        if let Summary::Run(s) = &r.summary {
            let d = &s.deadline;
            let causes: Vec<String> = d.causes.iter().map(|(c, n)| format!("{c} {n}")).collect();
            deadline.rows.push(vec![
                r.label.clone(),
                match &s.reason {
                    Some(why) => format!("aborted: {why}"),
                    None => "completed".into(),
                },
                d.misses.to_string(),
                d.budget.to_string(),
                format!("{:?}", d.verdict).to_uppercase(),
                causes.join(", "),
            ]);
            for (n, p) in &s.latency_ns {
                let us = |v: u64| format!("{:.1}", v as f64 / 1e3);
                lat.rows.push(vec![
                    r.label.clone(),
                    n.clone(),
                    us(p.p50),
                    us(p.p99),
                    us(p.p999),
                    us(p.max),
                    p.count.to_string(),
                ]);
            }
        }
    }
    let mut out = vec![tracking, surfaces];
    if !deadline.rows.is_empty() {
        out.push(deadline);
        out.push(lat);
    }
    out
}
