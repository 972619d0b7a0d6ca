//! `hil sim`: the whole loop in one process, with `summary.json`, `trajectory.csv` and a
//! short table.

use crate::cli::{CliError, NnArg, ScenarioArgs, SimArgs};
use crate::sim::{SimOutcome, simulate_to_csv, simulate_to_csv_and};
use crate::sim_record::SimRecorder;
use anyhow::Context as _;
use report::metrics::{FlightSummary, SurfaceSet, TrackingSet};
use scenario::{NnMode, Scenario};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Resolve `--scenario` / `--config` (default: the built-in `case1`) and `--nn`.
pub fn resolve_scenario(a: &ScenarioArgs, nn: Option<NnArg>) -> Result<Scenario, CliError> {
    let mut s = match (&a.scenario, &a.config) {
        (Some(_), Some(_)) => {
            return Err(CliError::Usage(
                "--scenario and --config are exclusive: give one".into(),
            ));
        }
        (_, Some(file)) => scenario::load(file),
        (Some(name), None) => scenario::builtin(name),
        (None, None) => scenario::builtin("case1"),
    }
    .map_err(|e| CliError::Usage(e.to_string()))?;
    if let Some(nn) = nn {
        s.controller.nn = match nn {
            NnArg::On => NnMode::On,
            NnArg::Off => NnMode::Off,
        };
    }
    Ok(s)
}

/// Create the output directory, or a usage error naming it.
pub fn prepare_out_dir(dir: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(dir).map_err(|e| {
        CliError::Usage(format!(
            "--out: cannot create the output directory {}: {e}",
            dir.display()
        ))
    })
}

/// Flight figures of a comparison run.
#[derive(Debug, Clone, Serialize)]
pub struct Baseline {
    /// Tracking with the networks off.
    pub tracking: TrackingSet,
    /// Surface use with the networks off.
    pub surfaces: SurfaceSet,
    /// Its trajectory digest.
    pub trajectory_digest: String,
    /// Whether it diverged.
    pub diverged: bool,
}

/// `baseline rms_post / nn rms_post` per channel.
#[derive(Debug, Clone, Serialize)]
pub struct Improvement {
    /// Alpha.
    pub alpha: Option<f64>,
    /// Beta.
    pub beta: Option<f64>,
    /// Phi.
    pub phi: Option<f64>,
}

/// `summary.json` of `hil sim`.
#[derive(Debug, Clone, Serialize)]
pub struct SimSummary {
    /// Scenario name.
    pub scenario: String,
    /// Always "sim".
    pub mode: &'static str,
    /// Seed of the run.
    pub seed: u64,
    /// Base frames simulated.
    pub frames: u64,
    /// Simulated time [s].
    pub sim_time_s: f64,
    /// Wall-clock time of the frame loop [s].
    pub wall_time_s: f64,
    /// `sim_time_s / wall_time_s`.
    pub realtime_factor: f64,
    /// SHA-256 of the state at every frame.
    pub trajectory_digest: String,
    /// The plant left its envelope.
    pub diverged: bool,
    /// When (null if it did not).
    pub diverged_at_s: Option<f64>,
    /// What left the envelope.
    pub diverged_reason: Option<String>,
    /// Flight figures.
    #[serde(flatten)]
    pub flight: FlightFields,
    /// The same run with the networks off (with `--compare-baseline`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline: Option<Baseline>,
    /// Baseline RMS-after-damage over this run's (with `--compare-baseline`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub improvement: Option<Improvement>,
    /// What the recorder wrote (null without a recording).
    pub recording: Option<serde_json::Value>,
}

/// The flight fields shared by every mode's summary.
#[derive(Debug, Clone, Serialize)]
pub struct FlightFields {
    /// Tracking.
    pub tracking: TrackingSet,
    /// Surfaces.
    pub surfaces: SurfaceSet,
    /// AME.
    pub ame: report::metrics::Ame,
    /// Networks.
    pub nn: report::metrics::NnFigures,
}

impl From<&FlightSummary> for FlightFields {
    fn from(f: &FlightSummary) -> Self {
        Self {
            tracking: f.tracking,
            surfaces: f.surfaces,
            ame: f.ame,
            nn: f.nn,
        }
    }
}

fn run_one(
    s: &Scenario,
    dir: &Path,
    recorder: Option<&mut SimRecorder>,
) -> Result<SimOutcome, CliError> {
    let path = dir.join("trajectory.csv");
    let file =
        std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
    let csv = std::io::BufWriter::new(file);
    let (outcome, _) = match recorder {
        Some(rec) => simulate_to_csv_and(s, csv, |r| rec.frame(r)),
        None => simulate_to_csv(s, csv),
    }
    .map_err(|e| CliError::Failed(anyhow::anyhow!("{}: {e}", path.display())))?;
    Ok(outcome)
}

/// `hil sim`.
pub fn sim(a: &SimArgs) -> Result<ExitCode, CliError> {
    let s = resolve_scenario(&a.scenario, a.nn)?;
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&s.name).join("sim"));
    prepare_out_dir(&dir)?;
    let config = write_config(&s, &dir)?;
    let recording = a.record.recording(&dir);
    let mut recorder = if recording.enabled() {
        Some(
            SimRecorder::start(&s, &config, &dir, &a.ipc_base, &recording)
                .map_err(|e| CliError::Failed(anyhow::anyhow!("starting the recorder: {e}")))?,
        )
    } else {
        None
    };
    let outcome = run_one(&s, &dir, recorder.as_mut())?;
    let recorded = recorder.map(|r| r.finish(&outcome, &dir));
    let f = &outcome.flight;
    let (baseline, improvement) = if a.compare_baseline {
        let mut b = s.clone();
        b.controller.nn = NnMode::Off;
        let bdir = dir.join("baseline");
        prepare_out_dir(&bdir)?;
        let bo = run_one(&b, &bdir, None)?;
        let ratio = |base: Option<f64>, nn: Option<f64>| match (base, nn) {
            (Some(b), Some(n)) if n > 0.0 => Some(b / n),
            _ => None,
        };
        let bt = &bo.flight.tracking;
        let imp = Improvement {
            alpha: ratio(bt.alpha.rms_post_deg, f.tracking.alpha.rms_post_deg),
            beta: ratio(bt.beta.rms_post_deg, f.tracking.beta.rms_post_deg),
            phi: ratio(bt.phi.rms_post_deg, f.tracking.phi.rms_post_deg),
        };
        let base = Baseline {
            tracking: bo.flight.tracking,
            surfaces: bo.flight.surfaces,
            trajectory_digest: bo.flight.trajectory_digest.clone(),
            diverged: bo.diverged.is_some(),
        };
        (Some(base), Some(imp))
    } else {
        (None, None)
    };
    let summary = SimSummary {
        scenario: s.name.clone(),
        mode: "sim",
        seed: s.seed,
        frames: f.frames,
        sim_time_s: f.sim_time_s,
        wall_time_s: outcome.wall_time_s,
        realtime_factor: f.sim_time_s / outcome.wall_time_s.max(1e-12),
        trajectory_digest: f.trajectory_digest.clone(),
        diverged: outcome.diverged.is_some(),
        diverged_at_s: outcome.diverged.as_ref().map(|d| d.0),
        diverged_reason: outcome.diverged.as_ref().map(|d| d.1.clone()),
        flight: f.into(),
        baseline,
        improvement,
        recording: recorded
            .as_ref()
            .map(|(exit, report)| recording_json(exit, report.as_ref())),
    };
    write_json(&dir.join("summary.json"), &summary)?;
    print_table(&s, &summary, &dir);
    Ok(if summary.diverged {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// The `recording` object of a summary, from the recorder's exit and report.
pub fn recording_json(
    exit: &crate::launcher::ChildExit,
    report: Option<&serde_json::Value>,
) -> serde_json::Value {
    let e = report.map(|r| &r["extra"]);
    let get = |k: &str| e.map_or(serde_json::Value::Null, |e| e[k].clone());
    serde_json::json!({
        "file": get("file"),
        "samples_per_topic": get("samples_per_topic"),
        "dropped": get("dropped"),
        "rows": get("rows"),
        "complete": get("complete"),
        "status": report.map_or(serde_json::Value::Null, |r| r["status"].clone()),
        "exit": exit.describe(),
    })
}

/// Write the resolved scenario (defaults filled in) as `DIR/config.toml`.
pub fn write_config(s: &Scenario, dir: &Path) -> Result<PathBuf, CliError> {
    let path = dir.join("config.toml");
    std::fs::write(&path, s.to_toml()).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// Pretty-print a summary to `path`.
pub fn write_json<T: Serialize>(path: &Path, v: &T) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(v).context("serialising the summary")?;
    std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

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
    o
}

fn print_table(s: &Scenario, sum: &SimSummary, dir: &Path) {
    runtime::say!(
        "hil sim {} (nn {}): {} frames, {:.3} s simulated in {:.3} s ({:.0}x real time)",
        s.name,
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
        runtime::say!(
            "recording {} ({} rows, {} dropped)",
            r["file"].as_str().unwrap_or("(live only)"),
            r["rows"],
            r["dropped"]
        );
    }
    runtime::say!("wrote {}", dir.display());
}
