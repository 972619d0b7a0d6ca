//! `hil run`'s engine: start the processes, wait until every port is connected, start them
//! together, watch them and the frames they publish, and stop them all when the run ends,
//! a child dies, or the user interrupts.
//!
//! The launcher is also the run's monitor (not real time): the same [`monitor::Monitor`] as
//! the recorder rebuilds each frame from the topics and feeds the same
//! [`FlightMetrics`] and trajectory writer as `hil sim`, so every mode reports the same way.

use crate::children::Children;
use crate::recording::Recording;
pub use crate::result::{LaunchError, MAX_MISSES_LISTED, RunResult, Status};
use crate::watch::send_control;
use frame::Process;
use ipc::{Delivery, Endpoint, RunControl, RunDomain};
use runtime::ProcessArgs;
use runtime::report::Report;
use scenario::{ControllerSlot, Mode, Scenario, WaitStrategy};
use std::path::Path;
use std::time::Duration;

/// Run the process set for `scenario` (already resolved: mode, duration and overrides
/// applied, `config` written), writing `trajectory.csv` and the latency logs into `dir`.
pub fn launch(
    scenario: &Scenario,
    config: &Path,
    dir: &Path,
    ipc_base: &Path,
    recording: &Recording,
) -> Result<RunResult, LaunchError> {
    let bins = crate::children::binary_dir()?;
    if scenario.pipeline.controller == ControllerSlot::Remote {
        crate::children::require(&bins, Process::Link)?;
    }
    let stale = ipc::remove_stale_runs(ipc_base);
    let run_id = crate::children::random_run_id();
    let domain = RunDomain::new(run_id, ipc_base)?;
    let lock = domain.lock()?;
    let _ = std::fs::remove_dir_all(dir.join("proc"));
    crate::attach::remove_stale(dir);
    let mut result = {
        let endpoint = Endpoint::open(
            &domain,
            "hil-launcher",
            delivery(scenario.pipeline.mode),
            runtime::wakeup(scenario),
        )?;
        let mut watch = crate::watch::Watch::new(scenario, dir, &endpoint, recording.enabled())?;
        let args = ProcessArgs::new(config.into(), run_id, dir.into(), ipc_base.into());
        // Held until the children are stopped: no other run takes the chain's core meanwhile.
        let (claim, unpinned) = claim_chain_core(scenario);
        let chain_core = claim.as_ref().map(runtime::sched::CoreClaim::core);
        let realtime_claims = hold_realtime_cores(scenario);
        // `cpu_idle = "poll"` where no cpuidle driver reads the stages' latency request.
        let (spinners, spin_warning) = keep_realtime_cores_polling(scenario);
        let restore = RestoreAffinity(runtime::sched::allowed_cores());
        let mut kids = start_children(&bins, &args, scenario, recording, chain_core)?;
        keep_off_the_chain(scenario, chain_core);
        match scenario.pipeline.controller {
            ControllerSlot::External => {
                crate::attach::write(&domain, scenario, config, dir)?;
                runtime::say!("{}", crate::attach::how_to_attach(scenario, dir));
            }
            ControllerSlot::Remote => runtime::say!(
                "waiting for the controller host: run `hil controller --link {}` there \
                 (the plant host listens on {})",
                scenario.pipeline.link.endpoint,
                scenario.pipeline.link.endpoint
            ),
            ControllerSlot::Builtin => {}
        }
        let outcome = crate::watch::supervise(&mut watch, &mut kids, &domain);
        // Whatever happened, no child outlives the run.
        send_control(&watch.control, run_id, RunControl::STOP, 0);
        kids.stop_all(Duration::from_secs(5));
        drop(claim);
        drop(realtime_claims);
        drop(restore);
        let idle_spinners = spinners.as_ref().map_or(Vec::new(), |s| s.cores().to_vec());
        drop(spinners);
        let mut r = watch.into_result(run_id, stale.runs.len(), outcome);
        r.chain_core = chain_core;
        r.idle_spinners = idle_spinners;
        r.launcher_warnings.extend(unpinned);
        r.launcher_warnings.extend(spin_warning);
        collect_children(&mut r, &kids, dir);
        r
    };
    // Every port of this process is closed here; remove what the run left.
    domain.remove_all();
    drop(lock);
    result.leftovers = domain.leftovers();
    Ok(result)
}

/// The loss policy of a mode's topics.
pub fn delivery(mode: Mode) -> Delivery {
    match mode {
        Mode::Lockstep => Delivery::Lossless,
        Mode::Realtime => Delivery::DropOldest,
    }
}

/// Lockstep with `pipeline.lockstep.share_core`: a core for the chain that no other run
/// on this machine holds, from the cores the launcher may use. `None` in real time (its
/// cores are `pipeline.realtime.cores`), with `share_core = false` or `wait = "spin"`, or
/// when other runs hold every core: then the chain runs unpinned, and the warning says so.
fn claim_chain_core(scenario: &Scenario) -> (Option<runtime::sched::CoreClaim>, Option<String>) {
    let p = &scenario.pipeline;
    // A spinning stage needs a core of its own: on the chain's core it would spin while
    // the stage it waits for cannot run.
    if p.mode != Mode::Lockstep || !p.lockstep.share_core || p.wait_strategy() == WaitStrategy::Spin
    {
        return (None, None);
    }
    let cores = runtime::sched::allowed_cores();
    match runtime::sched::CoreClaim::take(&cores) {
        Some(claim) => (Some(claim), None),
        None => (
            None,
            Some(format!(
                "pipeline.lockstep.share_core: other runs on this machine hold every core \
                 {cores:?}; the chain runs unpinned"
            )),
        ),
    }
}

/// Real time: hold the cores the stages are pinned to (those no other run holds), so that
/// a lockstep run started meanwhile puts its chain elsewhere. A core another run holds is
/// still used: real time pins where its configuration says.
fn hold_realtime_cores(scenario: &Scenario) -> Vec<runtime::sched::CoreClaim> {
    if scenario.pipeline.mode != Mode::Realtime {
        return Vec::new();
    }
    let mut wanted = scenario.pipeline.realtime.chain_cores();
    wanted.sort_unstable();
    wanted.dedup();
    wanted
        .into_iter()
        .filter_map(runtime::sched::CoreClaim::hold)
        .collect()
}

/// Real time with `cpu_idle = "poll"` on a machine whose kernel cannot act on the stages'
/// latency request: idle-priority spinners on the chain's cores while the run lasts
/// (`runtime::sched::IdleSpinners`).
fn keep_realtime_cores_polling(
    scenario: &Scenario,
) -> (Option<runtime::sched::IdleSpinners>, Option<String>) {
    if scenario.pipeline.mode != Mode::Realtime {
        return (None, None);
    }
    runtime::sched::keep_cores_polling(
        scenario.pipeline.realtime.cpu_idle,
        &scenario.pipeline.realtime.chain_cores(),
    )
}

fn start_children(
    bins: &Path,
    args: &ProcessArgs,
    scenario: &Scenario,
    recording: &Recording,
    chain_core: Option<usize>,
) -> Result<Children, LaunchError> {
    use crate::children::spawn_child;
    let mut kids = Children(Vec::new());
    let slot = scenario.pipeline.controller;
    let chain = ProcessArgs {
        chain_core,
        ..args.clone()
    };
    for p in Process::CHAIN {
        if p == Process::Controller && slot != ControllerSlot::Builtin {
            continue;
        }
        kids.0.push(spawn_child(bins, &chain, p, &[])?);
    }
    if slot == ControllerSlot::Remote {
        // The link stands in the controller's place.
        kids.0.push(spawn_child(bins, args, Process::Link, &[])?);
    }
    if recording.enabled() {
        let extra = recording.args();
        kids.0
            .push(spawn_child(bins, args, Process::Recorder, &extra)?);
    }
    Ok(kids)
}

/// The launcher's CPU mask, put back when dropped, however the run ends: a process that
/// launches several runs (`hil bench pipeline`) must not start the next one confined to
/// this one's other cores.
struct RestoreAffinity(Vec<usize>);

impl Drop for RestoreAffinity {
    fn drop(&mut self) {
        runtime::sched::set_affinity(&self.0);
    }
}

/// Keep the launcher (the monitor) off the chain's cores once the children are started
/// (they inherit its mask at start, which measured slower): in lockstep off the shared
/// core, on the other cores (measured faster than floating; README, Benchmarks); in real
/// time on a core no stage is pinned to.
fn keep_off_the_chain(scenario: &Scenario, chain_core: Option<usize>) {
    if let Some(c) = chain_core {
        let others: Vec<usize> = runtime::sched::allowed_cores()
            .into_iter()
            .filter(|&o| o != c)
            .collect();
        if !others.is_empty() {
            runtime::sched::set_affinity(&others);
        }
        return;
    }
    if scenario.pipeline.mode != Mode::Realtime {
        return;
    }
    if let Some(c) = runtime::sched::free_core(&scenario.pipeline.realtime.chain_cores()) {
        runtime::sched::pin(c);
    }
}

/// Exits and reports of the children, and what they say about the run's end.
fn collect_children(r: &mut RunResult, kids: &Children, dir: &Path) {
    for k in &kids.0 {
        if let Some(e) = &k.exit {
            r.exits.insert(k.name, e.clone());
        }
        let report = dir.join("proc").join(format!("{}.json", k.name));
        match std::fs::read_to_string(&report)
            .ok()
            .and_then(|t| serde_json::from_str::<Report>(&t).ok())
        {
            Some(v) => {
                r.reports.insert(k.name, v);
            }
            None => r
                .file_errors
                .push(format!("{}: missing or unreadable", report.display())),
        }
    }
    if let Some(e) = r
        .exits
        .get(&Process::Recorder)
        .filter(|e| !e.ok() && !e.stopped_by_launcher)
    {
        let line = format!("recorder {}", e.describe());
        if !r.file_errors.iter().any(|f| f.starts_with(&line)) {
            let detail = kids.detail(Process::Recorder);
            r.file_errors.push(format!("{line}{detail}"));
        }
    }
    if r.status == Status::Completed
        && let Some((name, e)) = r
            .exits
            .iter()
            .find(|(n, e)| **n != Process::Recorder && !e.ok())
    {
        r.status = Status::Aborted;
        r.reason = Some(format!("{} {}", name.binary(), e.describe()));
    }
}
