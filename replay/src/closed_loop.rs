//! Closed-loop comparison of two run directories: every `trajectory.csv` signal frame by
//! frame, and the summaries' flight figures side by side.

use crate::compare::{Pair, SignalDiff, Tolerances};
use report::metrics::{SurfaceUse, Tracking};
use rundir::summary::FlightFields;
use rundir::trajectory::{Column, Trajectory};
use serde::{Deserialize, Serialize};

/// The signals two runs can share: every `trajectory.csv` column but the frame's number
/// and time (the rows are matched by them).
pub fn signals() -> Vec<String> {
    compared_columns().map(|c| c.name().into_owned()).collect()
}

fn compared_columns() -> impl Iterator<Item = Column> {
    Column::all().filter(|c| !matches!(c, Column::Frame | Column::TimeS))
}

/// What two trajectories' comparison found.
#[derive(Debug, Clone, Serialize)]
pub struct TrajectoryDiff {
    /// Rows of the first run and of the second; frames past the shorter one are not
    /// compared (and make the runs differ).
    pub frames: [u64; 2],
    /// Every signal both files have, in the file's order.
    pub signals: Vec<SignalDiff>,
    /// Signals one of the files lacks (an older run's file): not compared.
    pub not_in_both: Vec<String>,
}

impl TrajectoryDiff {
    /// Whether every signal is within tolerance and both runs have the same frames.
    pub fn within_tolerance(&self) -> bool {
        self.frames[0] == self.frames[1] && self.signals.iter().all(|s| s.over_tolerance == 0)
    }
}

/// Compare `a` and `b` row by row (frame k against frame k).
pub fn diff_trajectories(a: &Trajectory, b: &Trajectory, tol: &Tolerances) -> TrajectoryDiff {
    let rows = a.rows().min(b.rows());
    let frames = a.get(Column::Frame).unwrap_or(&[]);
    let times = a.get(Column::TimeS).unwrap_or(&[]);
    let mut signals = Vec::new();
    let mut not_in_both = Vec::new();
    for c in compared_columns() {
        let name = c.name().into_owned();
        let (Some(x), Some(y)) = (a.get(c), b.get(c)) else {
            not_in_both.push(name);
            continue;
        };
        let t = tol.of(&name);
        let mut d = SignalDiff::new(name, t);
        for row in 0..rows {
            d.push(Pair {
                frame: frames.get(row).copied().unwrap_or(row as f64) as u64,
                t_s: times.get(row).copied().unwrap_or(f64::NAN),
                expected: x[row],
                actual: y[row],
            });
        }
        signals.push(d);
    }
    TrajectoryDiff {
        frames: [a.rows() as u64, b.rows() as u64],
        signals,
        not_in_both,
    }
}

/// The part of a `summary.json` (of `hil sim` or `hil run`) two runs are compared on.
#[derive(Debug, Clone, Deserialize)]
pub struct FlightOf {
    /// SHA-256 of the state at every frame.
    pub trajectory_digest: String,
    /// Base frames run.
    pub frames: u64,
    /// The plant left its envelope.
    pub diverged: bool,
    /// The flight figures.
    #[serde(flatten)]
    pub flight: FlightFields,
}

/// One flight figure of both runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricDelta {
    /// Its name: `tracking.alpha.rms_post_deg`, `surfaces.elevator.rms_rate_deg_s`, ...
    pub metric: String,
    /// The first run's value (null where it has none: no damage, no rms after it).
    pub a: Option<f64>,
    /// The second run's.
    pub b: Option<f64>,
}

impl MetricDelta {
    /// `b - a`, when both have the figure.
    pub fn delta(&self) -> Option<f64> {
        Some(self.b? - self.a?)
    }
}

/// The tracking and surface figures of both runs, in a fixed order.
pub fn metric_deltas(a: &FlightFields, b: &FlightFields) -> Vec<MetricDelta> {
    let mut out = Vec::new();
    let mut push = |metric: String, x: Option<f64>, y: Option<f64>| {
        out.push(MetricDelta { metric, a: x, b: y });
    };
    let tracking = |f: &FlightFields| [f.tracking.alpha, f.tracking.beta, f.tracking.phi];
    let channel = |t: &Tracking| [t.rms_pre_deg, t.rms_post_deg, Some(t.max_deg)];
    for ((name, ta), tb) in ["alpha", "beta", "phi"]
        .iter()
        .zip(tracking(a))
        .zip(tracking(b))
    {
        for ((field, x), y) in ["rms_pre_deg", "rms_post_deg", "max_deg"]
            .iter()
            .zip(channel(&ta))
            .zip(channel(&tb))
        {
            push(format!("tracking.{name}.{field}"), x, y);
        }
    }
    let surfaces = |f: &FlightFields| [f.surfaces.elevator, f.surfaces.aileron, f.surfaces.rudder];
    let uses = |s: &SurfaceUse| {
        [
            Some(s.max_abs_deg),
            Some(s.rms_deg),
            Some(s.saturated_fraction),
            Some(s.rms_rate_deg_s),
            s.rate_limited_fraction,
        ]
    };
    for ((name, sa), sb) in ["elevator", "aileron", "rudder"]
        .iter()
        .zip(surfaces(a))
        .zip(surfaces(b))
    {
        for ((field, x), y) in [
            "max_abs_deg",
            "rms_deg",
            "saturated_fraction",
            "rms_rate_deg_s",
            "rate_limited_fraction",
        ]
        .iter()
        .zip(uses(&sa))
        .zip(uses(&sb))
        {
            push(format!("surfaces.{name}.{field}"), x, y);
        }
    }
    out
}
