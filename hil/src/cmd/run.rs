//! `hil run`: the scenario through the real process set, with `summary.json`,
//! `trajectory.csv`, per-process reports and logs, and the deadline verdict.

use crate::args::{ControllerArg, RunArgs};
use crate::error::CliError;
use crate::launcher::launch;
use crate::prepare::{out_dir, prepare_out_dir, resolve_scenario, write_config, write_json};
use crate::summary::RunMode;
use scenario::ControllerSlot;
use std::process::ExitCode;

/// `hil run`.
pub fn run(a: &RunArgs) -> Result<ExitCode, CliError> {
    let mut s = resolve_scenario(&a.scenario, a.nn, &a.weights)?;
    if let Some(m) = a.mode {
        s.pipeline.mode = m.into();
    }
    if let Some(d) = a.duration {
        s.duration_s = d;
    }
    if let Some(n) = a.max_misses {
        s.pipeline.max_misses = n;
    }
    if let Some(f) = a.speed {
        s.pipeline.speed = f;
    }
    if let Some(c) = &a.controller {
        s.pipeline.controller = match c {
            ControllerArg::Builtin | ControllerArg::Fmu(_) => ControllerSlot::Builtin,
            ControllerArg::External => ControllerSlot::External,
            ControllerArg::Remote => ControllerSlot::Remote,
        };
        if let ControllerArg::Fmu(path) = c {
            crate::prepare::use_fmu(&mut s, path, &a.fmu);
        }
    }
    crate::prepare::fmu_args_alone(&a.fmu, s.controller.law)?;
    if let Some(l) = &a.link {
        s.pipeline.link.endpoint = l.clone();
    }
    if a.link_expose {
        s.pipeline.link.expose = true;
    }
    if let (Some(cert), Some(key)) = (&a.link_cert, &a.link_key) {
        s.pipeline.link.tls = Some(scenario::TlsSettings {
            certificate: std::fs::canonicalize(cert).unwrap_or(cert.clone()),
            private_key: std::fs::canonicalize(key).unwrap_or(key.clone()),
            mutual: a.link_client_ca.is_some(),
            root_ca: a
                .link_client_ca
                .as_ref()
                .map(|c| std::fs::canonicalize(c).unwrap_or(c.clone())),
        });
    }
    if s.pipeline.controller == ControllerSlot::Remote
        && (a.weights.load_weights.is_some() || a.weights.save_weights.is_some())
    {
        return Err(CliError::usage(
            "--load-weights and --save-weights name files on this host; with --controller \
             remote the networks live on the controller host (not supported yet)",
        ));
    }
    if let Some(t) = a.attach_timeout {
        s.pipeline.attach_timeout_s = t;
    }
    s.validate()
        .map_err(|e| CliError::usage(format!("after the command-line overrides: {e}")))?;
    crate::prepare::check_fmu(&mut s)?;
    let mode = RunMode::from(s.pipeline.mode);
    let dir = out_dir(a.out.as_deref(), &s, mode.name());
    prepare_out_dir(&dir)?;
    let config = write_config(&s, &dir)?;
    let config = std::fs::canonicalize(&config).unwrap_or(config);
    // Figures name the run by the path the user gave.
    let given_dir = dir.clone();
    let dir = std::fs::canonicalize(&dir).unwrap_or(dir);
    runtime::signals::install();
    let recording = a.record.recording(&dir);
    let r = launch(&s, &config, &dir, &a.ipc_base, &recording).map_err(anyhow::Error::from)?;
    let mut summary = crate::run_summary::run_summary(&s, &r);
    summary.flight.controller.name = match &summary.link {
        Some(l) => l.peer.as_ref().map(|p| format!("remote: {p}")),
        // An external controller's node name; a controller FMU's is the metrics' own.
        None => r
            .controller_name
            .clone()
            .or(summary.flight.controller.name.take()),
    };
    if let Err(e) = write_json(&dir.join("summary.json"), &summary) {
        summary.file_errors.push(format!("{e:#}"));
    }
    crate::table::print_run(&summary, &dir);
    for e in &summary.file_errors {
        runtime::complain!("error: output: {e}");
    }
    if a.plot {
        // A run that failed still plots up to where it stopped; a figure that cannot be
        // drawn is reported and does not change the run's exit code.
        if let Err(e) = crate::cmd::plot::draw(&given_dir, &[], None, crate::args::PlotFormat::Both)
        {
            runtime::complain!("error: --plot: {e}");
        }
    }
    Ok(if summary.passed() {
        ExitCode::SUCCESS
    } else if r.attach_failed {
        // Nobody attached: the run could not be what was asked for (bad input).
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    })
}
