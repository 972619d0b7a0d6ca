//! The per-sample cost of the chain's transport, inside one process so that no wake-up,
//! context switch or second core is in it: a `PlantState` (240 bytes) stamped, loaned,
//! sent and copied out again, against a bounded `std::sync::mpsc` channel moving the same
//! value in the same run. The rows are what one chain hop costs a lockstep frame: in a run
//! each chain topic has three subscribers (the next stage, the launcher, the recorder),
//! and a stage that sleeps pays the event's system calls once per batch. With futex
//! wake-ups a notify costs a system call only when a subscriber sleeps, so their rows (where
//! nobody does) are the notify's cost on the frames where the next stage is still busy. A bare system call
//! is measured beside them, because what it costs differs tenfold between machines.

use ipc::{Delivery, Endpoint, PlantState, RunDomain, Topic, Wakeup};
use std::hint::black_box;
use std::time::Duration;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    ipc::quiet_logging();
    let base = std::env::temp_dir().join(format!("hil-bench-sample-path-{}", std::process::id()));
    let domain = RunDomain::new(ipc::RunId::new(0xbe9c), &base)?;
    let lock = domain.lock()?;
    let result = bench(&domain);
    domain.remove_all();
    drop(lock);
    let _ = std::fs::remove_dir_all(&base);
    result
}

fn bench(domain: &RunDomain) -> Result<(), Box<dyn std::error::Error>> {
    let value = PlantState::default();
    let mut frame = 0u64;

    let (tx, rx) = std::sync::mpsc::sync_channel::<PlantState>(64);
    let baseline = benchkit::time(200, || {
        tx.send(black_box(value)).ok();
        rx.recv().ok()
    });

    // What the kernel charges for the least a system call can do: the event rows pay three
    // (the notifier's `sendto`, the listener's `ppoll` and `recvfrom`).
    // SAFETY: getppid has no preconditions and cannot fail.
    let syscall = benchkit::time(200, || unsafe { libc::getppid() });

    let mut rows = Vec::new();
    for (name, wakeup, subscribers) in [
        ("ipc poll, 1 subscriber", Wakeup::Poll, 1),
        ("ipc poll, 3 subscribers", Wakeup::Poll, 3),
        ("ipc event, 1 subscriber", Wakeup::Event, 1),
        ("ipc event, 3 subscribers", Wakeup::Event, 3),
        ("ipc futex, none asleep, 1 sub", Wakeup::Futex, 1),
        ("ipc futex, none asleep, 3 subs", Wakeup::Futex, 3),
    ] {
        let publisher_ep = Endpoint::open(domain, "bench-pub", Delivery::Lossless, wakeup)?;
        let subscriber_ep = Endpoint::open(domain, "bench-sub", Delivery::Lossless, wakeup)?;
        let publisher = publisher_ep.publisher::<PlantState>(Topic::State)?;
        let subs = (0..subscribers)
            .map(|_| subscriber_ep.subscriber::<PlantState>(Topic::State, ipc::qos::CHAIN_BUFFER))
            .collect::<Result<Vec<_>, _>>()?;
        let t = benchkit::time(200, || {
            frame += 1;
            publisher.send(black_box(value), frame, 0.0).ok();
            let mut got = 0.0;
            for s in &subs {
                if let Ok(Some(v)) = s.try_recv() {
                    got += v.header.sim_time_s;
                }
                if wakeup == Wakeup::Event {
                    // Consume the wake-up as a stage does when it wakes (ppoll, then the
                    // listener's read); the sample is already there, so nobody sleeps.
                    s.wait(Duration::ZERO).ok();
                }
            }
            got
        });
        rows.push((name, t));
    }

    benchkit::header(
        "one PlantState sample: send, then each subscriber receives it (one process)",
        "mpsc",
    );
    benchkit::row("std mpsc sync_channel (baseline)", &baseline, &baseline);
    benchkit::row("one system call (getppid)", &syscall, &baseline);
    for (name, t) in &rows {
        benchkit::row(name, t, &baseline);
    }
    Ok(())
}
