//! The bare ring of `hil bench realtime`: four processes pass the chain's own samples
//! (`PlantState`, `Measurement`, `Command`, `Surfaces`, the same sizes and topics) around
//! over iceoryx2 with the chain's delivery (a full queue drops its oldest), wake-ups
//! (futex or events, `--futex`), queue depth, cores, SCHED_FIFO priorities, mlockall and
//! timer slack, and no models. The first node is the timing master as the plant is: it
//! sleeps until frame k's start, publishes, and waits for frame k to come round until the
//! chain's deadline (the period less `pipeline.plant_budget_us`). What the chain costs
//! beyond this is its own.

use crate::args::{RingNodeArgs, RingRole};
use crate::error::CliError;
use ipc::{
    Command, Delivery, Endpoint, Measurement, PlantState, RunDomain, Sample, Surfaces, Wakeup,
    clock,
};
use latency::Percentiles;
use serde::{Deserialize, Serialize};
use std::process::ExitCode;
use std::time::Duration;

/// What the master measured (its `--out` file).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RingResult {
    /// Frames run.
    pub frames: u64,
    /// Frames that did not come round by their deadline.
    pub misses: u64,
    /// Of those, frames whose start the master itself woke late for by half the budget
    /// or more (the chain's `plant_woke_late`).
    pub woke_late_misses: u64,
    /// Publish of frame k to its return [ns].
    pub turnaround_ns: Percentiles,
    /// The master's wake-up lateness [ns].
    pub wake_late_ns: Percentiles,
    /// The turnaround's histogram at 1 us (`latency::microsecond_counts`).
    pub turnaround_us: Vec<[u64; 2]>,
    /// The master's wake-up lateness at 1 us, likewise.
    #[serde(default)]
    pub wake_late_us: Vec<[u64; 2]>,
    /// How the nodes woke: `futex` or `event` (`--futex`); `auto` in files from before.
    #[serde(default)]
    pub wait: scenario::WaitStrategy,
}

fn fail(e: impl std::fmt::Display) -> CliError {
    CliError::failed(format!("ring: {e}"))
}

/// A transport failure with iceoryx2's own error (its source) in the message.
fn ipc_fail(e: ipc::IpcError) -> CliError {
    fail(runtime::chain(&e))
}

/// `hil bench ring-node` (internal).
pub fn node(a: &RingNodeArgs) -> Result<ExitCode, CliError> {
    for w in runtime::sched::apply(&runtime::sched::Settings {
        core: a.core,
        fifo_priority: a.priority,
        lock_memory: true,
        timer_slack_ns: 1,
        poll_idle: a.poll_idle,
    }) {
        runtime::complain!("ring {:?}: {w}", a.role);
    }
    let domain = RunDomain::new(a.run_id, &a.ipc_base).map_err(ipc_fail)?;
    let name = format!("ring-{:?}", a.role).to_lowercase();
    let wakeup = if a.futex {
        Wakeup::Futex
    } else {
        Wakeup::Event
    };
    let ep = Endpoint::open(&domain, &name, Delivery::DropOldest, wakeup).map_err(ipc_fail)?;
    match a.role {
        RingRole::Plant => master(a, &ep),
        RingRole::Sensor => forward::<PlantState, Measurement>(&ep),
        RingRole::Controller => forward::<Measurement, Command>(&ep),
        RingRole::Actuator => forward::<Command, Surfaces>(&ep),
    }
}

/// A stage without a model: each sample in becomes one out, the frame kept.
fn forward<In: Sample, Out: Sample>(ep: &Endpoint) -> Result<ExitCode, CliError> {
    let sub = ep
        .subscriber::<In>(In::TOPIC, ipc::qos::CHAIN_BUFFER)
        .map_err(ipc_fail)?;
    let out = ep.publisher::<Out>(Out::TOPIC).map_err(ipc_fail)?;
    let mut idle = std::time::Instant::now();
    loop {
        while let Some(s) = sub.try_recv().map_err(ipc_fail)? {
            let f = s.header().frame;
            out.send(Out::default(), f, 0.0).map_err(ipc_fail)?;
            if f == u64::MAX {
                return Ok(ExitCode::SUCCESS);
            }
            idle = std::time::Instant::now();
        }
        if idle.elapsed() > Duration::from_secs(10) {
            return Err(fail("nothing arrived for 10 s: the master is gone"));
        }
        sub.wait(Duration::from_millis(100)).map_err(ipc_fail)?;
    }
}

fn master(a: &RingNodeArgs, ep: &Endpoint) -> Result<ExitCode, CliError> {
    let out = ep
        .publisher::<PlantState>(PlantState::TOPIC)
        .map_err(ipc_fail)?;
    let sub = ep
        .subscriber::<Surfaces>(Surfaces::TOPIC, ipc::qos::CHAIN_BUFFER)
        .map_err(ipc_fail)?;
    // Start when the ring is closed: every node connected (a sample sent before would be
    // lost), frame 0 a little after.
    let until = std::time::Instant::now() + Duration::from_secs(10);
    while out.connections().1 < 1 || sub.connections().0 < 1 {
        if std::time::Instant::now() > until {
            return Err(fail("the other nodes did not connect within 10 s"));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    std::thread::sleep(Duration::from_millis(100));
    let t0 = if a.t0_ns > 0 {
        a.t0_ns
    } else {
        clock::monotonic_ns() + 50_000_000
    };
    let mut turnaround = latency::histogram();
    let mut wake = latency::histogram();
    let (mut misses, mut woke_late) = (0u64, 0u64);
    for k in 0..a.frames {
        let scheduled = t0 + k * a.period_ns;
        runtime::sched::sleep_until(scheduled, 0);
        let late = clock::monotonic_ns().saturating_sub(scheduled);
        let _ = wake.record(late.max(1));
        let published = out.send(PlantState::default(), k, 0.0).map_err(ipc_fail)?;
        let deadline = scheduled + a.budget_ns;
        loop {
            match sub.try_recv().map_err(ipc_fail)? {
                Some(s) if s.header.frame == k => {
                    let _ =
                        turnaround.record(clock::monotonic_ns().saturating_sub(published).max(1));
                    break;
                }
                Some(_) => continue,
                None => {
                    let now = clock::monotonic_ns();
                    if now >= deadline {
                        misses += 1;
                        woke_late += u64::from(late >= a.budget_ns / 2);
                        break;
                    }
                    sub.wait(Duration::from_nanos(deadline - now))
                        .map_err(ipc_fail)?;
                }
            }
        }
    }
    out.send(PlantState::default(), u64::MAX, 0.0)
        .map_err(ipc_fail)?;
    let r = RingResult {
        frames: a.frames,
        misses,
        woke_late_misses: woke_late,
        turnaround_ns: Percentiles::of(&turnaround),
        wake_late_ns: Percentiles::of(&wake),
        turnaround_us: latency::microsecond_counts(&turnaround),
        wake_late_us: latency::microsecond_counts(&wake),
        wait: if a.futex {
            scenario::WaitStrategy::Futex
        } else {
            scenario::WaitStrategy::Event
        },
    };
    let text = serde_json::to_string(&r).map_err(fail)?;
    if let Some(p) = &a.out {
        std::fs::write(p, text).map_err(|e| fail(format!("{}: {e}", p.display())))?;
    }
    Ok(ExitCode::SUCCESS)
}
