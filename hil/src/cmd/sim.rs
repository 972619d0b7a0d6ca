//! `hil sim`: the whole chain in one process, with `summary.json`, `trajectory.csv` and a
//! short table.

use crate::args::SimArgs;
use crate::error::CliError;
use crate::prepare::{out_dir, prepare_out_dir, resolve_scenario, write_config, write_json};
use crate::sim::{SimOutcome, simulate_to_csv_and};
use crate::sim_feed::SimFeed;
use crate::summary::{Baseline, Improvement, RunMode, SimSummary};
use anyhow::Context as _;
use rundir::controller_log::ControllerLogWriter;
use scenario::{NnMode, Scenario};
use std::path::Path;
use std::process::ExitCode;

fn run_one(s: &Scenario, dir: &Path, feed: Option<&mut SimFeed>) -> Result<SimOutcome, CliError> {
    let path = dir.join("trajectory.csv");
    let file = runtime::files::create_replacing(&path)
        .with_context(|| format!("creating {}", path.display()))?;
    let csv = std::io::BufWriter::new(file);
    let steps_path = dir.join(rundir::controller_log::FILE);
    let steps_file = runtime::files::create_replacing(&steps_path)
        .with_context(|| format!("creating {}", steps_path.display()))?;
    let mut steps =
        ControllerLogWriter::new(std::io::BufWriter::new(steps_file), s.base_period_s())
            .with_context(|| format!("writing {}", steps_path.display()))?;
    let mut feed = feed;
    let (outcome, _) = simulate_to_csv_and(s, csv, |r| {
        if r.controller.is_some() {
            steps
                .push(r.frame, r.command.as_array())
                .map_err(|e| std::io::Error::other(format!("{}: {e}", steps_path.display())))?;
        }
        match feed.as_mut() {
            Some(f) => f.frame(r),
            None => Ok(()),
        }
    })
    .map_err(|e| match e {
        // The trajectory, the controller's log or the recorder's feed (the I/O error names
        // which); anything else (a trim, a weights file) names its own file.
        sim::SimError::Io(io) => CliError::failed(format!("writing {}: {io}", dir.display())),
        e => CliError::failed(e.to_string()),
    })?;
    steps
        .finish()
        .with_context(|| format!("writing {}", steps_path.display()))?;
    Ok(outcome)
}

/// The summary of one simulation, without baseline or recording.
fn summary_of(s: &Scenario, outcome: &SimOutcome) -> SimSummary {
    let f = &outcome.flight;
    SimSummary {
        scenario: s.name.clone(),
        mode: RunMode::Sim,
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
        baseline: None,
        improvement: None,
        bias: None,
        recording: None,
        machine: Some(crate::doctor::machine_facts()),
    }
}

/// Simulate `s` into run directory `dir` (config, trajectory, summary), as `hil sim`
/// without recording or baseline does.
pub(crate) fn simulate_into(s: &Scenario, dir: &Path) -> Result<SimSummary, CliError> {
    prepare_out_dir(dir)?;
    write_config(s, dir)?;
    let outcome = run_one(s, dir, None)?;
    let summary = summary_of(s, &outcome);
    write_json(&dir.join("summary.json"), &summary)?;
    Ok(summary)
}

/// The same scenario with the networks in `mode` (off, or the null model), for
/// `--compare-baseline`. `DIR/<name>` is a run directory of its own (config, summary,
/// trajectory), so `hil plot` can overlay it.
fn baseline(s: &Scenario, dir: &Path, mode: NnMode, name: &str) -> Result<Baseline, CliError> {
    let mut b = s.clone();
    b.controller.nn = mode;
    // The networks-on run saves its weights; a baseline has none worth saving (it would
    // overwrite them).
    b.controller.save_weights = None;
    let bdir = dir.join(name);
    prepare_out_dir(&bdir)?;
    write_config(&b, &bdir)?;
    let bo = run_one(&b, &bdir, None)?;
    write_json(&bdir.join("summary.json"), &summary_of(&b, &bo))?;
    Ok(Baseline {
        tracking: bo.flight.tracking,
        surfaces: bo.flight.surfaces,
        trajectory_digest: bo.flight.trajectory_digest.clone(),
        diverged: bo.diverged.is_some(),
    })
}

/// Baseline RMS after the damage over the run's, per channel.
fn improvement(base: &Baseline, nn: &SimOutcome) -> Improvement {
    let ratio = |base: Option<f64>, nn: Option<f64>| match (base, nn) {
        (Some(b), Some(n)) if n > 0.0 => Some(b / n),
        _ => None,
    };
    let (bt, t) = (&base.tracking, &nn.flight.tracking);
    Improvement {
        alpha: ratio(bt.alpha.rms_post_deg, t.alpha.rms_post_deg),
        beta: ratio(bt.beta.rms_post_deg, t.beta.rms_post_deg),
        phi: ratio(bt.phi.rms_post_deg, t.phi.rms_post_deg),
    }
}

/// `hil sim`.
pub fn sim(a: &SimArgs) -> Result<ExitCode, CliError> {
    let mut s = resolve_scenario(&a.scenario, a.nn, &a.weights)?;
    if let Some(crate::args::ControllerArg::Fmu(path)) = &a.controller {
        crate::prepare::use_fmu(&mut s, path, &a.fmu);
        s.validate()
            .map_err(|e| CliError::usage(format!("after the command-line overrides: {e}")))?;
    }
    crate::prepare::fmu_args_alone(&a.fmu, s.controller.law)?;
    crate::prepare::check_fmu(&mut s)?;
    if s.controller.law == scenario::Law::Fmu && a.compare_baseline {
        return Err(CliError::usage(
            "--compare-baseline compares the built-in law's networks on and off: not for a controller FMU",
        ));
    }
    let dir = out_dir(a.out.as_deref(), &s, "sim");
    prepare_out_dir(&dir)?;
    let config = write_config(&s, &dir)?;
    let recording = a.record.recording(&dir);
    let mut feed = if recording.enabled() {
        Some(
            SimFeed::start(&s, &config, &dir, &a.ipc_base, &recording)
                .map_err(|e| CliError::error(e).context("starting the recorder"))?,
        )
    } else {
        None
    };
    let outcome = run_one(&s, &dir, feed.as_mut())?;
    // The recorder closes its file while the baseline runs and the summary is made.
    if let Some(f) = feed.as_mut() {
        f.end_frames(&outcome);
    }
    let compared = a
        .compare_baseline
        .then(|| -> Result<_, CliError> {
            let off = baseline(&s, &dir, NnMode::Off, "baseline")?;
            let bias = baseline(&s, &dir, NnMode::Bias, "bias")?;
            let imp = improvement(&off, &outcome);
            Ok((off, imp, bias))
        })
        .transpose();
    let own = summary_of(&s, &outcome);
    let (recorded, recording_failed) = match feed.map(|f| f.finish(&outcome, &dir)) {
        Some((r, failed)) => (Some(r), failed),
        None => (None, None),
    };
    let (baseline, improvement, bias) = match compared? {
        Some((b, i, bias)) => (Some(b), Some(i), Some(bias)),
        None => (None, None, None),
    };
    let summary = SimSummary {
        baseline,
        improvement,
        bias,
        recording: recorded,
        ..own
    };
    write_json(&dir.join("summary.json"), &summary)?;
    crate::table::print_sim(&summary, &dir);
    if let Some(e) = &recording_failed {
        runtime::complain!("error: output: {e}");
    }
    if a.plot {
        let compare: Vec<_> = if a.compare_baseline {
            vec![dir.join("baseline"), dir.join("bias")]
        } else {
            Vec::new()
        };
        crate::cmd::plot::draw(&dir, &compare, None, crate::args::PlotFormat::Both)?;
    }
    Ok(if summary.diverged || recording_failed.is_some() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
