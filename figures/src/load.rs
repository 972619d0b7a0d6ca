//! Reading a run directory back for `hil plot`: `config.toml`, `summary.json`,
//! `trajectory.csv` and `latency/*.hlog`, each checked, so a missing or cut file is named.

use latency::LoggedInterval;
use rundir::summary::{RunMode, RunSummary, SimSummary};
use rundir::trajectory::{Channel, Column, Surface, Trajectory};
use scenario::Scenario;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a run directory cannot be plotted. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// A file every run writes is not there.
    #[error("{path}: missing (is {dir} a run directory of hil sim or hil run?)")]
    Missing {
        /// The file.
        path: PathBuf,
        /// The run directory.
        dir: PathBuf,
    },
    /// The file exists and cannot be read.
    #[error("{path}: {source}")]
    Unreadable {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// `summary.json` or `config.toml` does not parse (cut short, or not hil's).
    #[error("{path}: {what}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Where and what.
        what: String,
    },
    /// `trajectory.csv` does not read (its line says where).
    #[error("{path}: {source}")]
    Trajectory {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        source: rundir::TrajectoryError,
    },
    /// `trajectory.csv` reads, and has fewer rows than the run made.
    #[error("{path}: line {line}: {what}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong with it.
        what: String,
    },
    /// A latency log does not read.
    #[error(transparent)]
    Log(#[from] latency::ReadLogError),
}

/// Either command's `summary.json`.
#[derive(Debug, Clone)]
pub enum Summary {
    /// From `hil sim`.
    Sim(Box<SimSummary>),
    /// From `hil run`.
    Run(Box<RunSummary>),
}

impl Summary {
    /// Frames the run made.
    pub fn frames(&self) -> u64 {
        match self {
            Summary::Sim(s) => s.frames,
            Summary::Run(s) => s.frames,
        }
    }

    /// The flight figures.
    pub fn flight(&self) -> &rundir::summary::FlightFields {
        match self {
            Summary::Sim(s) => &s.flight,
            Summary::Run(s) => &s.flight,
        }
    }

    /// `sim`, `lockstep` or `realtime`.
    pub fn mode(&self) -> RunMode {
        match self {
            Summary::Sim(_) => RunMode::Sim,
            Summary::Run(s) => s.mode,
        }
    }
}

/// The columns every figure needs.
fn required_columns() -> Vec<Column> {
    let mut c = vec![Column::TimeS, Column::Frame];
    for ch in [Channel::Alpha, Channel::Beta, Channel::Phi] {
        c.extend([Column::angle(ch), Column::Reference(ch)]);
    }
    for s in Surface::ALL {
        c.extend([Column::Command(s), Column::Position(s)]);
    }
    c
}

/// Everything `hil plot` reads of one run.
#[derive(Debug, Clone)]
pub struct RunData {
    /// The run directory as given.
    pub dir: PathBuf,
    /// The name the legends give the run: the directory as given.
    pub label: String,
    /// The resolved scenario it flew (`config.toml`).
    pub scenario: Scenario,
    /// Its `summary.json`.
    pub summary: Summary,
    /// Its `trajectory.csv`.
    pub trajectory: Trajectory,
    /// Its latency logs `(measurement, intervals)`, in the order of
    /// [`latency::MEASUREMENTS`]; empty for `hil sim`.
    pub latency: Vec<(String, Vec<LoggedInterval>)>,
}

fn read(path: &Path, dir: &Path) -> Result<String, LoadError> {
    std::fs::read_to_string(path).map_err(|source| match source.kind() {
        std::io::ErrorKind::NotFound => LoadError::Missing {
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
        },
        _ => LoadError::Unreadable {
            path: path.to_path_buf(),
            source,
        },
    })
}

#[derive(Deserialize)]
struct ModeOnly {
    mode: RunMode,
}

fn parse_summary(path: &Path, text: &str) -> Result<Summary, LoadError> {
    let parse = |what: String| LoadError::Parse {
        path: path.to_path_buf(),
        what,
    };
    let mode: ModeOnly = serde_json::from_str(text).map_err(|e| parse(e.to_string()))?;
    let mut de = serde_json::Deserializer::from_str(text);
    let path_err = |e: serde_path_to_error::Error<serde_json::Error>| {
        parse(format!("{}: {}", e.path(), e.inner()))
    };
    Ok(match mode.mode {
        RunMode::Sim => Summary::Sim(Box::new(
            serde_path_to_error::deserialize(&mut de).map_err(path_err)?,
        )),
        _ => Summary::Run(Box::new(
            serde_path_to_error::deserialize(&mut de).map_err(path_err)?,
        )),
    })
}

impl RunData {
    /// Read run directory `dir`.
    pub fn load(dir: &Path) -> Result<Self, LoadError> {
        let config = dir.join("config.toml");
        let text = read(&config, dir)?;
        let scenario = scenario::parse(&text, &config).map_err(|e| LoadError::Parse {
            path: config.clone(),
            what: e.to_string(),
        })?;
        let path = dir.join("summary.json");
        let summary = parse_summary(&path, &read(&path, dir)?)?;
        let path = dir.join("trajectory.csv");
        let trajectory =
            Trajectory::parse(&read(&path, dir)?, &required_columns()).map_err(|source| {
                LoadError::Trajectory {
                    path: path.clone(),
                    source,
                }
            })?;
        // A run stopped early (aborted, diverged) writes the rows it made and says so in
        // frames; fewer rows than that is a file cut at a line end.
        if (trajectory.rows() as u64) < summary.frames() {
            return Err(LoadError::Csv {
                path,
                line: trajectory.rows() + 2,
                what: format!(
                    "{} rows, summary.json says the run made {} frames: the file was cut short",
                    trajectory.rows(),
                    summary.frames()
                ),
            });
        }
        // The logs summary.json lists, found by name under this directory (a run
        // directory may have been moved since).
        let mut latency = Vec::new();
        if let Summary::Run(s) = &summary {
            for (name, _) in latency::MEASUREMENTS {
                let file = format!("{name}.hlog");
                if s.latency_logs.iter().any(|l| Path::new(l).ends_with(&file)) {
                    let p = dir.join("latency").join(&file);
                    if !p.exists() {
                        return Err(LoadError::Missing {
                            path: p,
                            dir: dir.to_path_buf(),
                        });
                    }
                    latency.push((name.to_string(), latency::read_log(&p)?));
                }
            }
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            label: dir.display().to_string(),
            scenario,
            summary,
            trajectory,
            latency,
        })
    }
}
