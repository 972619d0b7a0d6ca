//! `hil controller`: the controller host of a run whose plant is on another computer. It
//! asks the plant host's link for the run (`link-proc hello`), checks the scenario when
//! asked to, then starts this host's half of the set in a domain of its own: the link
//! and the built-in controller (or leaves the slot to an external client), and supervises
//! them until the plant host ends the run. Exit codes: 0 the run completed, 1 it failed,
//! 2 bad input, nobody to join, or a scenario that differs.

use crate::args::{ControllerHostArgs, WeightsArgs};
use crate::children::{ChildExit, Children};
use crate::error::CliError;
use crate::prepare::{prepare_out_dir, resolve_scenario, write_json};
use anyhow::Context;
use ipc::{RunDomain, RunId, Site};
use runtime::hello::Hello;
use runtime::{Process, ProcessArgs, Report, SiteArg, StageReport};
use scenario::{ControllerSlot, LinkEndpoint};
use serde::Serialize;
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// `controller-host.json`: how this host's half of the run went.
#[derive(Debug, Serialize)]
struct HostSummary {
    run_id: RunId,
    plant_host: String,
    link: String,
    external: bool,
    completed: bool,
    reason: Option<String>,
    exits: BTreeMap<Process, ChildExit>,
    reports: BTreeMap<Process, Report>,
    leftover_files: Vec<String>,
}

/// Parts of the scenario that are the plant host's to choose: how the set runs, how long,
/// and what the run is called.
const MAY_DIFFER: [&str; 4] = ["pipeline", "duration_s", "name", "description"];

/// `hil controller`.
pub fn controller(a: &ControllerHostArgs) -> Result<ExitCode, CliError> {
    LinkEndpoint::parse(&a.link)
        .map_err(|e| CliError::usage(format!("--link {:?}: {e}", a.link)))?;
    if !(a.connect_timeout > 0.0 && a.connect_timeout <= 3600.0) {
        return Err(CliError::usage(format!(
            "--connect-timeout {}: allowed range (0, 3600] s",
            a.connect_timeout
        )));
    }
    let ours = if a.scenario.scenario.is_some() || a.scenario.config.is_some() {
        Some(resolve_scenario(
            &a.scenario,
            None,
            &WeightsArgs::default(),
        )?)
    } else {
        None
    };
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/controller-host"));
    prepare_out_dir(&dir)?;
    let dir = std::fs::canonicalize(&dir).unwrap_or(dir);
    let _ = std::fs::remove_dir_all(dir.join("proc"));
    let bins = crate::children::binary_dir().map_err(anyhow::Error::from)?;
    crate::children::require(&bins, Process::Link).map_err(anyhow::Error::from)?;
    runtime::signals::install();
    let mut tls: Vec<OsString> = Vec::new();
    for (flag, v) in [
        ("--tls-ca", &a.tls_ca),
        ("--tls-cert", &a.tls_cert),
        ("--tls-key", &a.tls_key),
    ] {
        if let Some(p) = v {
            tls.push(flag.into());
            tls.push(p.into());
        }
    }
    // 1. The hello: the run id and the plant host's resolved scenario.
    let status = std::process::Command::new(bins.join("link-proc"))
        .arg("hello")
        .arg("--connect")
        .arg(&a.link)
        .arg("--out")
        .arg(&dir)
        .arg("--timeout")
        .arg(a.connect_timeout.to_string())
        .args(&tls)
        .status()
        .context("starting link-proc hello")?;
    if !status.success() {
        // It said why on stderr.
        return Ok(ExitCode::from(if status.code() == Some(2) { 2 } else { 1 }));
    }
    let config = dir.join("config.toml");
    let s = scenario::load(&config).map_err(|e| {
        CliError::usage(format!(
            "the plant host's scenario ({}): {e}",
            config.display()
        ))
    })?;
    if s.pipeline.controller != ControllerSlot::Remote {
        return Err(CliError::usage(
            "the plant host's run does not expect a remote controller",
        ));
    }
    let hello: Hello = crate::summary::read(&dir.join("hello.json"))
        .map_err(|e| CliError::usage(e.to_string()))?;
    if let Some(ours) = &ours {
        let diff = ours.differences(&s, &MAY_DIFFER);
        if !diff.is_empty() {
            return Err(CliError::usage(format!(
                "the plant host's scenario {:?} differs from {:?} in {}; refusing to fly it \
                 (run without --scenario/--config to fly the plant host's)",
                s.name,
                ours.name,
                diff.join(", ")
            )));
        }
    }
    let run_id = hello.run_id;
    // 2. This host's domain of the run (an earlier run's attach file goes first).
    crate::attach::remove_stale(&dir);
    ipc::remove_stale_runs(&a.ipc_base);
    let domain =
        RunDomain::at(run_id, &a.ipc_base, Site::Controller).map_err(anyhow::Error::from)?;
    let lock = domain.lock().map_err(anyhow::Error::from)?;
    let args = ProcessArgs {
        site: SiteArg::Controller,
        ..ProcessArgs::new(config.clone(), run_id, dir.clone(), a.ipc_base.clone())
    };
    let mut link_args: Vec<OsString> = vec!["--connect".into(), a.link.clone().into()];
    link_args.extend(tls);
    let mut kids = Children(Vec::new());
    let spawned = crate::children::spawn_child(&bins, &args, Process::Link, &link_args)
        .map(|k| kids.0.push(k))
        .and_then(|_| {
            if a.external {
                return Ok(());
            }
            crate::children::spawn_child(&bins, &args, Process::Controller, &[])
                .map(|k| kids.0.push(k))
        });
    if let Err(e) = spawned {
        kids.abort_all(Duration::from_millis(500));
        domain.remove_all();
        return Err(anyhow::Error::from(e).into());
    }
    if a.external {
        crate::attach::write(&domain, &s, &config, &dir).map_err(anyhow::Error::from)?;
        runtime::say!("{}", crate::attach::how_to_attach(&s, &dir));
    }
    runtime::say!(
        "hil controller: run {} of {} from {} ({}), {} controller",
        hello.run_id,
        s.name,
        hello.plant_host,
        match s.pipeline.mode {
            scenario::Mode::Lockstep => "lockstep",
            scenario::Mode::Realtime => "real time",
        },
        if a.external {
            "an external"
        } else {
            "the built-in"
        }
    );
    // 3. Until this host's half ends: the link leaves after the plant host's STOP.
    let reason = supervise(&mut kids, a.external);
    kids.stop_all(Duration::from_secs(5));
    let mut exits = BTreeMap::new();
    let mut reports = BTreeMap::new();
    for k in &kids.0 {
        if let Some(e) = &k.exit {
            exits.insert(k.name, e.clone());
        }
        let path = dir.join("proc").join(format!("{}.json", k.name));
        if let Some(r) = std::fs::read_to_string(&path)
            .ok()
            .and_then(|t| serde_json::from_str::<Report>(&t).ok())
        {
            reports.insert(k.name, r);
        }
    }
    domain.remove_all();
    drop(lock);
    let leftovers: Vec<String> = domain
        .leftovers()
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let completed = reason.is_none() && exits.values().all(ChildExit::ok);
    let nobody = exits
        .get(&Process::Link)
        .is_some_and(|e| e.exit_code == Some(2));
    let summary = HostSummary {
        run_id,
        plant_host: hello.plant_host.clone(),
        link: a.link.clone(),
        external: a.external,
        completed,
        reason: reason.clone(),
        exits,
        reports,
        leftover_files: leftovers,
    };
    write_json(&dir.join("controller-host.json"), &summary)?;
    let link = summary
        .reports
        .get(&Process::Link)
        .and_then(|r| match &r.extra {
            StageReport::Link(l) => Some(l),
            _ => None,
        });
    match (&reason, link) {
        (None, Some(l)) if completed => runtime::say!(
            "hil controller: run {} completed: {} messages received, {} sent, {} missing",
            hello.run_id,
            l.received,
            l.sent,
            l.gaps
        ),
        _ => runtime::complain!(
            "error: hil controller: run {} failed: {}",
            hello.run_id,
            reason
                .as_deref()
                .unwrap_or("a process failed (see controller-host.json)")
        ),
    }
    Ok(if completed {
        ExitCode::SUCCESS
    } else if nobody {
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    })
}

/// Watch this host's processes: the first one to fail takes the others down. Returns why
/// the run failed here, if it did.
fn supervise(kids: &mut Children, external: bool) -> Option<String> {
    let mut link_done: Option<Instant> = None;
    loop {
        if let Some((name, e)) = kids.check() {
            if !e.ok() {
                let why = format!("{} {}{}", name.binary(), e.describe(), kids.detail(name));
                kids.abort_all(Duration::from_millis(500));
                return Some(why);
            }
            if name == Process::Link {
                link_done = Some(Instant::now());
            }
        }
        if kids.0.iter().all(|k| k.exit.is_some()) {
            return None;
        }
        // The link left cleanly: the controller has its STOP and follows at once.
        if link_done.is_some_and(|t| t.elapsed() > Duration::from_secs(5))
            || (external && link_done.is_some())
        {
            return None;
        }
        if runtime::signals::stop_requested() {
            kids.abort_all(Duration::from_millis(500));
            return Some(format!(
                "interrupted by {}",
                runtime::signals::name(runtime::signals::stop_signal())
            ));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}
