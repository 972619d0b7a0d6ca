//! The controller host's side: in the plant's place for the controller. It connects to the
//! plant host's link, waits until the controller here is connected (the built-in one, or
//! an external client), says so, then publishes each measurement and the run control that
//! arrive, and sends each command back with this host's share of the round trip.

use crate::envelope::{self, Envelope, Kind, Sequence};
use crate::shared::Shared;
use crate::zcfg::{self, Side, Tls};
use ipc::{Command, Measurement, RunControl, Topic};
use runtime::{Ctx, Outcome, ProcessError, StageReport, WaitError};
use scenario::{LinkEndpoint, Mode};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::qos::CongestionControl;

fn link_err(e: impl std::fmt::Display) -> ProcessError {
    ProcessError::Link(zcfg::msg(e))
}

/// Run the controller host's side until the plant host's STOP.
pub fn run(ctx: &mut Ctx, endpoint: &str, tls: Option<Tls>) -> Result<Outcome, ProcessError> {
    let s = ctx.scenario.clone();
    let ep = LinkEndpoint::parse(endpoint)
        .map_err(|e| ProcessError::Config(format!("--connect {endpoint:?}: {e}")))?;
    crate::realtime(ctx);
    let session = zcfg::open(
        Side::Controller,
        &ep,
        tls.as_ref(),
        s.pipeline.link.lease_ms,
    )
    .map_err(ProcessError::Link)?;
    let alive = session
        .liveliness()
        .declare_subscriber(zcfg::ALIVE_PLANT)
        .history(true)
        .wait()
        .map_err(link_err)?;
    let lockstep = s.pipeline.mode == Mode::Lockstep;
    let measurements = ctx.endpoint.publisher::<Measurement>(Topic::Measurement)?;
    let control = ctx.endpoint.publisher::<RunControl>(Topic::Control)?;
    let down = session
        .declare_subscriber(zcfg::KEY_DOWN)
        .wait()
        .map_err(link_err)?;
    let up = session
        .declare_publisher(zcfg::KEY_UP)
        .congestion_control(if lockstep {
            CongestionControl::Block
        } else {
            CongestionControl::Drop
        })
        .express(true)
        .wait()
        .map_err(link_err)?;
    let shared = Arc::new(Shared::default());
    let step = s.decimation().max(1);
    let tx_shared = shared.clone();
    let domain = ctx.endpoint.domain().clone();
    let poll = s.pipeline.wait == scenario::WaitStrategy::Poll;
    let watchdog = ctx.watchdog();
    let run_id = domain.run_id();
    let sender = crate::shared::spawn_with_ports(
        domain,
        runtime::delivery(&s),
        runtime::wakeup(&s),
        |e| e.subscriber::<Command>(Topic::Command, ipc::qos::CHAIN_BUFFER),
        move |sub| {
            let mut inbox = runtime::Inbox::new(sub, run_id, lockstep, poll, "command");
            send_commands(&tx_shared, &mut inbox, &up, step, watchdog);
        },
    )
    .map_err(ProcessError::Link)?;
    // Wait for this host's controller: a subscriber of the measurements and a publisher of
    // the commands (the sending thread sees the latter).
    let wait = crate::attach_wait(ctx);
    let started = Instant::now();
    while measurements.connections().1 < 1 || !shared.peer_ready.load(Ordering::Acquire) {
        if runtime::signals::stop_requested() {
            shared.quit.store(true, Ordering::Release);
            let _ = sender.join();
            return Err(WaitError::Stopped.into());
        }
        if started.elapsed() > wait {
            shared.quit.store(true, Ordering::Release);
            let _ = sender.join();
            return Err(ProcessError::NoPeer(format!(
                "no controller connected on this host within {:.1} s",
                wait.as_secs_f64()
            )));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let _token = session
        .liveliness()
        .declare_token(zcfg::ALIVE_CONTROLLER)
        .wait()
        .map_err(link_err)?;
    let result = receive(&shared, &down, &alive, &measurements, &control);
    if result.is_err() {
        // The controller here must not wait for a STOP that will never cross.
        let _ = control.send_raw(RunControl {
            run_id: run_id.get(),
            command: RunControl::STOP,
            reserved: 0,
            t0_ns: 0,
        });
    }
    shared.quit.store(true, Ordering::Release);
    let _ = sender.join();
    // Let the last command leave before the session closes.
    let _ = session.close().wait();
    let report = shared.report("controller", ep.zenoh(tls.is_some()), None, tls.is_some());
    let frames = result?;
    Ok(Outcome {
        frames,
        inbox: runtime::InboxCounters::default(),
        extra: StageReport::Link(report),
    })
}

/// Measurements and run control from the plant host, published here until its STOP.
/// Returns the frames received.
fn receive(
    shared: &Shared,
    down: &zcfg::FifoSub,
    alive: &zcfg::FifoSub,
    measurements: &ipc::Pub<Measurement>,
    control: &ipc::Pub<RunControl>,
) -> Result<u64, ProcessError> {
    let mut seq = Sequence::default();
    let mut frames = 0u64;
    let mut last_frame = None;
    loop {
        if let Some(f) = shared.fault() {
            return Err(ProcessError::Link(f));
        }
        if runtime::signals::stop_requested() {
            return Err(WaitError::Stopped.into());
        }
        let msg = match down.recv_timeout(Duration::from_millis(20)) {
            Ok(Some(m)) => m,
            Ok(None) => {
                if let Ok(Some(t)) = alive.try_recv()
                    && t.kind() == zenoh::sample::SampleKind::Delete
                {
                    return Err(ProcessError::Link(format!(
                        "the plant host's link left{} (its run ended or was killed, or the network is down)",
                        last_frame
                            .map(|k| format!(" after frame {k}"))
                            .unwrap_or_default()
                    )));
                }
                continue;
            }
            Err(e) => return Err(link_err(e)),
        };
        let now = ipc::clock::monotonic_ns();
        let bytes = msg.payload().to_bytes();
        let (e, rest) = envelope::decode(&bytes)
            .map_err(|e| ProcessError::Link(format!("a message from the plant host: {e}")))?;
        seq.saw(e.seq);
        shared.received.store(seq.received, Ordering::Relaxed);
        shared.gaps.store(seq.gaps, Ordering::Relaxed);
        let bad = |e: envelope::DecodeError| {
            ProcessError::Link(format!("a message from the plant host: {e}"))
        };
        match e.kind {
            Kind::Measurement => {
                let m: Measurement = envelope::sample(e.kind, rest).map_err(bad)?;
                let k = m.header.frame;
                shared.times.put(k, now, 0);
                measurements.send(m, k, m.header.sim_time_s)?;
                if m.flags & ipc::flags::FINAL == 0 {
                    shared.frames_received.fetch_add(1, Ordering::Relaxed);
                }
                frames = k;
                last_frame = Some(k);
            }
            Kind::Control => {
                let c: RunControl = envelope::sample(e.kind, rest).map_err(bad)?;
                // The plant host's t0 means nothing on this clock; the controller waits for
                // its measurements, not for a time.
                control.send_raw(RunControl { t0_ns: 0, ..c })?;
                if c.command == RunControl::STOP {
                    return Ok(frames);
                }
            }
            Kind::Command => {
                return Err(ProcessError::Link("a command from the plant host".into()));
            }
        }
    }
}

/// Commands of this host's controller, sent to the plant host with this host's share of
/// the round trip: measurement in -> command out, and the controller -> link hop.
fn send_commands(
    shared: &Shared,
    inbox: &mut runtime::Inbox<Command>,
    up: &zenoh::pubsub::Publisher<'_>,
    step: u64,
    watchdog: Duration,
) {
    while inbox.connections().0 == 0 {
        if shared.quitting() {
            return;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    shared.peer_ready.store(true, Ordering::Release);
    let mut buf = Vec::with_capacity(envelope::SIZE + size_of::<Command>());
    let mut frame = 0u64;
    let mut waiting = Instant::now();
    while !shared.quitting() {
        let deadline = ipc::clock::monotonic_ns() + 20_000_000;
        let r = match inbox.next(frame, Some(deadline), watchdog) {
            Ok(Some(r)) => r,
            Ok(None) => {
                if waiting.elapsed() > 2 * watchdog {
                    shared.fail(format!("no command from the controller for frame {frame}"));
                    return;
                }
                continue;
            }
            Err(WaitError::Stopped) => return,
            Err(e) => {
                shared.fail(e.to_string());
                return;
            }
        };
        waiting = Instant::now();
        let now = ipc::clock::monotonic_ns();
        let c = r.sample;
        let k = c.header.frame;
        let far_ns = shared
            .times
            .get(k)
            .map_or(0, |(t, _)| now.saturating_sub(t));
        let e = Envelope {
            kind: Kind::Command,
            seq: shared.next_seq(),
            a_ns: far_ns,
            b_ns: r.hop_ns(),
        };
        envelope::encode(&e, &c, &mut buf);
        if let Err(err) = up.put(buf.clone()).wait() {
            shared.fail(format!("sending: {}", zcfg::msg(err)));
            return;
        }
        if r.is_final() {
            shared.done.store(true, Ordering::Release);
            return;
        }
        shared.frames_sent.fetch_add(1, Ordering::Relaxed);
        frame = k + step;
    }
}
