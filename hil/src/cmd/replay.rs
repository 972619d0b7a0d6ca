//! `hil replay` (open loop: a run's measurements into a controller) and `hil diff` (closed
//! loop: two runs signal by signal); the comparisons are the `replay` crate's.

use crate::args::{DiffArgs, ReplayArgs, ReplayController, ScenarioArgs, WeightsArgs};
use crate::error::CliError;
use crate::prepare::{out_dir, prepare_out_dir, resolve_scenario, write_json};
use replay::closed_loop::{self, FlightOf, MetricDelta, TrajectoryDiff};
use replay::{Pair, SignalDiff, Tolerances, first_divergence, open_loop};
use rundir::trajectory::{Column, Trajectory};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// A run directory's `trajectory.csv`, with the columns `required`; a missing or foreign
/// file is bad input naming it.
fn read_trajectory(dir: &Path, required: &[Column], only: bool) -> Result<Trajectory, CliError> {
    read_table(&dir.join("trajectory.csv"), required, only)
}

/// A file in the trajectory's format (`trajectory.csv`, `controller.csv`).
fn read_table(path: &Path, required: &[Column], only: bool) -> Result<Trajectory, CliError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        let hint = if e.kind() == std::io::ErrorKind::NotFound {
            " (a run recorded by an older hil: run it again)"
        } else {
            ""
        };
        CliError::usage(format!("{}: {e}{hint}", path.display()))
    })?;
    let parsed = if only {
        Trajectory::parse_only(&text, required)
    } else {
        Trajectory::parse(&text, required)
    };
    parsed.map_err(|e| {
        let hint = match &e {
            rundir::TrajectoryError::MissingColumn { .. } => {
                " (a run recorded by an older hil: run it again)"
            }
            _ => "",
        };
        CliError::usage(format!("{}: {e}{hint}", path.display()))
    })
}

/// `replay.json`.
#[derive(Debug, Serialize)]
struct ReplayJson {
    /// The run replayed.
    run_dir: PathBuf,
    /// Its scenario's name.
    scenario: String,
    /// The controller under test: `builtin`, or `external NAME`.
    controller: String,
    /// The changes made to it (`--set`, `--nn`, `--load-weights`).
    changes: Vec<String>,
    /// Controller steps replayed.
    steps: u64,
    /// Of those, the ones whose command reached the chain after its frame (real time).
    late_steps: u64,
    /// Flight time they cover [s].
    flight_s: f64,
    /// Wall time: reading trajectory.csv, and the controller steps alone [s].
    read_s: f64,
    compute_s: f64,
    /// Flight time over the steps' wall time.
    speed_x_realtime: f64,
    /// Every command within its tolerance.
    within_tolerance: bool,
    /// Every command bit for bit.
    identical: bool,
    /// The first sample over tolerance (expected: recorded, actual: replayed).
    first_divergence: Option<Divergence>,
    /// Per command signal.
    signals: Vec<SignalDiff>,
}

#[derive(Debug, Serialize)]
struct Divergence {
    signal: String,
    #[serde(flatten)]
    at: Pair,
}

fn divergence(signals: &[SignalDiff]) -> Option<Divergence> {
    first_divergence(signals).map(|(s, at)| Divergence {
        signal: s.into(),
        at,
    })
}

/// The replay through an external controller: this process stands in for the sensor
/// (`launcher::replay_feed`) and the client attaches to `dir/attach.json`.
fn external(
    a: &ReplayArgs,
    s: &scenario::Scenario,
    dir: &Path,
    steps: &Trajectory,
    recorded: &Trajectory,
    tol: &Tolerances,
) -> Result<(open_loop::Replay, String), CliError> {
    let mut s = s.clone();
    // Open loop is lockstep whatever the run was: the client answers each step.
    s.pipeline.mode = scenario::Mode::Lockstep;
    s.pipeline.speed = 1.0;
    s.pipeline.controller = scenario::ControllerSlot::External;
    if let Some(t) = a.attach_timeout {
        s.pipeline.attach_timeout_s = t;
    }
    let config = dir.join("config.toml");
    std::fs::write(&config, s.to_toml())
        .map_err(|e| CliError::failed(format!("writing {}: {e}", config.display())))?;
    runtime::signals::install();
    let mut feed = launcher::replay_feed::ExternalFeed::attach(&s, &config, dir, &a.ipc_base)
        .map_err(|e| match e {
            launcher::replay_feed::FeedError::NoController { .. } => CliError::usage(e.to_string()),
            _ => CliError::error(e),
        })?;
    let name = format!("external {}", feed.name.clone().unwrap_or_default());
    let mut last = 0;
    let r = open_loop::replay_through(steps, recorded, tol, |frame, _, y| {
        last = frame;
        feed.step(frame, y).map_err(|e| runtime::chain(&e))
    });
    feed.finish(last);
    let r = r.map_err(|e| CliError::failed(format!("{}: {e}", a.run_dir.display())))?;
    Ok((r, name.trim_end().to_string()))
}

fn changes(a: &ReplayArgs) -> Vec<String> {
    let mut c: Vec<String> = a.set.iter().map(|s| format!("--set {s}")).collect();
    if let Some(nn) = a.nn {
        c.push(format!("--nn {nn:?}").to_lowercase());
    }
    if let Some(w) = &a.load_weights {
        c.push(format!("--load-weights {}", w.display()));
    }
    c
}

/// `hil replay`.
pub fn replay(a: &ReplayArgs) -> Result<ExitCode, CliError> {
    let config = a.run_dir.join("config.toml");
    if !config.is_file() {
        return Err(CliError::usage(format!(
            "{}: no such file: RUN_DIR must be a run directory of `hil run` or `hil sim`",
            config.display()
        )));
    }
    let scenario_args = ScenarioArgs {
        scenario: None,
        config: Some(config),
        set: a.set.clone(),
    };
    let weights = WeightsArgs {
        load_weights: a.load_weights.clone(),
        save_weights: None,
    };
    let mut s = resolve_scenario(&scenario_args, a.nn, &weights)?;
    // A replay learns nothing worth keeping: the run's own weights file stays as it was.
    s.controller.save_weights = None;
    let tol = Tolerances::parse(&a.tol, &open_loop::signals())
        .map_err(|e| CliError::usage(e.to_string()))?;
    let t0 = Instant::now();
    let steps = read_table(
        &a.run_dir.join(rundir::controller_log::FILE),
        &rundir::controller_log::columns(),
        false,
    )?;
    let recorded = read_trajectory(&a.run_dir, &open_loop::trajectory_columns(), true)?;
    let read_s = t0.elapsed().as_secs_f64();
    let dir = out_dir(a.out.as_deref(), &s, "replay");
    prepare_out_dir(&dir)?;
    let (r, controller) = match a.controller {
        ReplayController::Builtin => (
            open_loop::replay(&s, &steps, &recorded, &tol)
                .map_err(|e| CliError::usage(format!("{}: {e}", a.run_dir.display())))?,
            "builtin".to_string(),
        ),
        ReplayController::External => external(a, &s, &dir, &steps, &recorded, &tol)?,
    };
    let within = r.signals.iter().all(|s| s.over_tolerance == 0);
    let json = ReplayJson {
        run_dir: a.run_dir.clone(),
        scenario: s.name.clone(),
        controller,
        changes: changes(a),
        steps: r.steps,
        late_steps: r.late_steps,
        flight_s: r.last_t_s,
        read_s,
        compute_s: r.compute_s,
        speed_x_realtime: r.last_t_s / r.compute_s.max(1e-12),
        within_tolerance: within,
        identical: r.signals.iter().all(|s| s.differing == 0),
        first_divergence: divergence(&r.signals),
        signals: r.signals,
    };
    let path = dir.join("replay.json");
    write_json(&path, &json)?;
    if a.json {
        let text = serde_json::to_string_pretty(&json).map_err(CliError::failed)?;
        println!("{text}");
    } else {
        print_replay(&json, &path);
    }
    Ok(if within {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else {
        format!("{x:.3e}")
    }
}

/// A value as it is, exactly (shortest round-trip form), in scientific notation where
/// plain digits would run long.
fn exact(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e7).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

fn signal_table(signals: &[SignalDiff], expected: &str, actual: &str) -> String {
    use std::fmt::Write as _;
    let mut t = format!(
        "  {:<24} {:>9} {:>10} {:>10} {:>8}  first over tolerance\n",
        "signal", "tol", "max |d|", "max rel", "over"
    );
    for s in signals {
        let first = match &s.first_over {
            Some(p) => format!(
                "frame {} (t {:.3} s): {expected} {}, {actual} {}",
                p.frame,
                p.t_s,
                exact(p.expected),
                exact(p.actual)
            ),
            None => "-".into(),
        };
        let _ = writeln!(
            t,
            "  {:<24} {:>9} {:>10} {:>10} {:>8}  {first}",
            s.signal,
            num(s.tolerance_abs),
            num(s.max_abs),
            num(s.max_rel),
            s.over_tolerance
        );
    }
    t
}

fn print_replay(j: &ReplayJson, path: &Path) {
    println!(
        "replay of {} ({}, {}{}): {} controller steps{}, {:.3} s of flight",
        j.run_dir.display(),
        j.scenario,
        j.controller,
        if j.changes.is_empty() {
            String::new()
        } else {
            format!(", {}", j.changes.join(" "))
        },
        j.steps,
        if j.late_steps > 0 {
            format!(
                " ({} of them late: their commands reached the chain after their frame)",
                j.late_steps
            )
        } else {
            String::new()
        },
        j.flight_s
    );
    println!(
        "  read trajectory.csv in {:.1} ms; {} steps in {:.1} ms: {:.0}x real time{}",
        j.read_s * 1e3,
        j.steps,
        j.compute_s * 1e3,
        j.speed_x_realtime,
        if j.controller.starts_with("external") {
            " (round trips to the client)"
        } else {
            ""
        }
    );
    print!("{}", signal_table(&j.signals, "recorded", "replayed"));
    match &j.first_divergence {
        None if j.identical => println!("result: identical (every command bit for bit)"),
        None => println!("result: within tolerance"),
        Some(d) => println!(
            "result: DIFFERS from frame {} (t {:.3} s), {}: recorded {}, replayed {}",
            d.at.frame,
            d.at.t_s,
            d.signal,
            exact(d.at.expected),
            exact(d.at.actual)
        ),
    }
    println!("wrote {}", path.display());
}

/// `hil diff --json`.
#[derive(Debug, Serialize)]
struct DiffJson {
    run_a: PathBuf,
    run_b: PathBuf,
    /// Equal trajectory digests: bit-identical states at every frame.
    same_digest: bool,
    within_tolerance: bool,
    /// The first sample over tolerance (expected: RUN_A, actual: RUN_B); a frame count that
    /// differs shows as signal `frames` at the shorter run's end.
    first_divergence: Option<Divergence>,
    #[serde(flatten)]
    trajectory: TrajectoryDiff,
    metrics: Vec<MetricRow>,
    /// The command that overlays both runs' figures.
    plot: String,
}

#[derive(Debug, Serialize)]
struct MetricRow {
    #[serde(flatten)]
    m: MetricDelta,
    delta: Option<f64>,
}

fn read_flight(dir: &Path) -> Result<FlightOf, CliError> {
    rundir::summary::read(&dir.join("summary.json")).map_err(|e| CliError::usage(e.to_string()))
}

/// `hil diff`.
pub fn diff(a: &DiffArgs) -> Result<ExitCode, CliError> {
    let fa = read_flight(&a.run_a)?;
    let fb = read_flight(&a.run_b)?;
    let required = [Column::Frame, Column::TimeS];
    let ta = read_trajectory(&a.run_a, &required, false)?;
    let tb = read_trajectory(&a.run_b, &required, false)?;
    let tol = Tolerances::parse(&a.tol, &closed_loop::signals())
        .map_err(|e| CliError::usage(e.to_string()))?;
    let d = closed_loop::diff_trajectories(&ta, &tb, &tol);
    let within = d.within_tolerance();
    let mut first = divergence(&d.signals);
    let shorter = d.frames[0].min(d.frames[1]);
    if d.frames[0] != d.frames[1] && first.as_ref().is_none_or(|f| f.at.frame >= shorter) {
        first = Some(Divergence {
            signal: "frames".into(),
            at: Pair {
                frame: shorter,
                t_s: f64::NAN,
                expected: d.frames[0] as f64,
                actual: d.frames[1] as f64,
            },
        });
    }
    let metrics = closed_loop::metric_deltas(&fa.flight, &fb.flight)
        .into_iter()
        .map(|m| MetricRow {
            delta: m.delta(),
            m,
        })
        .collect();
    let j = DiffJson {
        run_a: a.run_a.clone(),
        run_b: a.run_b.clone(),
        same_digest: fa.trajectory_digest == fb.trajectory_digest,
        within_tolerance: within,
        first_divergence: first,
        trajectory: d,
        metrics,
        plot: format!(
            "hil plot {} --compare {}",
            a.run_a.display(),
            a.run_b.display()
        ),
    };
    if a.json {
        let text = serde_json::to_string_pretty(&j).map_err(CliError::failed)?;
        println!("{text}");
    } else {
        print_diff(&j, &fa, &fb);
    }
    Ok(if within {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn print_diff(j: &DiffJson, fa: &FlightOf, fb: &FlightOf) {
    println!(
        "A {} ({} frames{}), B {} ({} frames{})",
        j.run_a.display(),
        fa.frames,
        if fa.diverged { ", diverged" } else { "" },
        j.run_b.display(),
        fb.frames,
        if fb.diverged { ", diverged" } else { "" },
    );
    println!(
        "  trajectory digests {}",
        if j.same_digest { "equal" } else { "differ" }
    );
    let differing: Vec<SignalDiff> = j
        .trajectory
        .signals
        .iter()
        .filter(|s| s.differing > 0)
        .cloned()
        .collect();
    let same = j.trajectory.signals.len() - differing.len();
    println!(
        "  {} of {} signals bit for bit equal over {} frames{}",
        same,
        j.trajectory.signals.len(),
        j.trajectory.frames[0].min(j.trajectory.frames[1]),
        if j.trajectory.not_in_both.is_empty() {
            String::new()
        } else {
            format!(
                "; not in both files: {}",
                j.trajectory.not_in_both.join(", ")
            )
        }
    );
    if !differing.is_empty() {
        print!("{}", signal_table(&differing, "A", "B"));
    }
    println!("  {:<40} {:>12} {:>12} {:>12}", "metric", "A", "B", "B - A");
    let cell = |x: Option<f64>| x.map_or("-".into(), |v| format!("{v:.6}"));
    for r in &j.metrics {
        println!(
            "  {:<40} {:>12} {:>12} {:>12}",
            r.m.metric,
            cell(r.m.a),
            cell(r.m.b),
            cell(r.delta)
        );
    }
    match &j.first_divergence {
        None => println!("result: within tolerance"),
        Some(d) if d.signal == "frames" => println!(
            "result: DIFFERS: A has {} frames, B {}",
            d.at.expected, d.at.actual
        ),
        Some(d) => println!(
            "result: DIFFERS from frame {} (t {:.3} s), {}: A {}, B {}",
            d.at.frame,
            d.at.t_s,
            d.signal,
            exact(d.at.expected),
            exact(d.at.actual)
        ),
    }
    println!("overlay: {}", j.plot);
}
