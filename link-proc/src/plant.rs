//! The plant host's side: in the controller's place in the chain. It answers the
//! controller host's hello, waits until that host's controller is connected, then
//! forwards every measurement (and the launcher's START and STOP) and publishes each
//! command that comes back, with the round trip measured on this host's clock.

use crate::envelope::{self, Envelope, Kind, Sequence};
use crate::hello::{FORMAT, Greeting, Hello};
use crate::shared::Shared;
use crate::zcfg::{self, Side, Tls};
use ipc::{Command, LinkTiming, Measurement, RunControl, Topic, flags};
use runtime::{Ctx, Outcome, ProcessError, StageReport, WaitError};
use scenario::{LinkEndpoint, Mode};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::qos::CongestionControl;

fn link_err(e: impl std::fmt::Display) -> ProcessError {
    ProcessError::Link(zcfg::msg(e))
}

/// Run the plant host's side until the launcher's STOP.
pub fn run(ctx: &mut Ctx) -> Result<Outcome, ProcessError> {
    let s = ctx.scenario.clone();
    let link = &s.pipeline.link;
    let ep = LinkEndpoint::parse(&link.endpoint)
        .map_err(|e| ProcessError::Config(format!("pipeline.link.endpoint: {e}")))?;
    let tls = link.tls.as_ref().map(|t| Tls {
        root_ca: t.root_ca.clone(),
        certificate: Some(t.certificate.clone()),
        private_key: Some(t.private_key.clone()),
        mutual: t.mutual,
    });
    crate::realtime(ctx);
    let session =
        zcfg::open(Side::Plant, &ep, tls.as_ref(), link.lease_ms).map_err(ProcessError::Link)?;
    let run_id = ctx.endpoint.domain().run_id();
    let hello = serde_json::to_string(&Hello {
        format: FORMAT.into(),
        run_id,
        scenario: s.to_toml(),
        plant_host: zcfg::host_name(),
        layouts: crate::hello::layouts(),
    })
    .map_err(|e| ProcessError::Link(format!("hello: {e}")))?;
    let peer: Arc<Mutex<Option<String>>> = Arc::default();
    let peer_in = peer.clone();
    let _hello = session
        .declare_queryable(zcfg::KEY_HELLO)
        .callback(move |q| {
            let g: Greeting = q
                .payload()
                .and_then(|p| serde_json::from_slice(&p.to_bytes()).ok())
                .unwrap_or_default();
            if let Ok(mut p) = peer_in.lock() {
                *p = Some(g.host);
            }
            let _ = q.reply(zcfg::KEY_HELLO, hello.clone()).wait();
        })
        .wait()
        .map_err(link_err)?;
    let _token = session
        .liveliness()
        .declare_token(zcfg::ALIVE_PLANT)
        .wait()
        .map_err(link_err)?;
    let alive = session
        .liveliness()
        .declare_subscriber(zcfg::ALIVE_CONTROLLER)
        .history(true)
        .wait()
        .map_err(link_err)?;
    runtime::say!(
        "link-proc: listening on {}; waiting for `hil controller --link {}` on the controller host",
        ep.zenoh(tls.is_some()),
        link.endpoint
    );
    // The controller host's link declares its token once its controller is connected.
    let wait = crate::attach_wait(ctx);
    let started = Instant::now();
    loop {
        match alive.recv_timeout(Duration::from_millis(20)) {
            Ok(Some(t)) if t.kind() == zenoh::sample::SampleKind::Put => break,
            Ok(_) => {}
            Err(e) => return Err(link_err(e)),
        }
        if runtime::signals::stop_requested() {
            return Err(WaitError::Stopped.into());
        }
        if started.elapsed() > wait {
            return Err(ProcessError::NoPeer(format!(
                "no controller host connected to {} within {:.1} s (run `hil controller --link {}` there)",
                ep.zenoh(tls.is_some()),
                wait.as_secs_f64(),
                link.endpoint
            )));
        }
    }
    let lockstep = s.pipeline.mode == Mode::Lockstep;
    let congestion = if lockstep {
        CongestionControl::Block
    } else {
        CongestionControl::Drop
    };
    let down = session
        .declare_publisher(zcfg::KEY_DOWN)
        .congestion_control(congestion)
        .express(true)
        .wait()
        .map_err(link_err)?;
    let up = session
        .declare_subscriber(zcfg::KEY_UP)
        .wait()
        .map_err(link_err)?;
    let shared = Arc::new(Shared::default());
    let rx_shared = shared.clone();
    let receiver = crate::shared::spawn_with_ports(
        ctx.endpoint.domain().clone(),
        runtime::delivery(&s),
        runtime::wakeup(&s),
        |e| {
            Ok((
                e.publisher::<Command>(Topic::Command)?,
                e.publisher::<LinkTiming>(Topic::Link)?,
            ))
        },
        move |(commands, timing)| receive(&rx_shared, &up, &alive, &commands, &timing),
    )
    .map_err(ProcessError::Link)?;
    // In the controller's place: it forwards the measurements of controller frames.
    let mut inbox = ctx
        .input::<Measurement>(Topic::Measurement, "measurement")?
        .skips_of(
            frame::Schedule::of(&ctx.scenario),
            runtime::Process::Controller,
        );
    let result = forward(ctx, &shared, &down, &mut inbox);
    shared.quit.store(true, Ordering::Release);
    let _ = receiver.join();
    let _ = session.close().wait();
    let peer = peer.lock().ok().and_then(|p| p.clone());
    let report = shared.report("plant", ep.zenoh(tls.is_some()), peer, tls.is_some());
    let frames = result?;
    Ok(Outcome {
        frames,
        inbox: inbox.counters,
        extra: StageReport::Link(report),
    })
}

/// The sending half: START, every measurement, and after the last command the launcher's
/// STOP. Returns the frames forwarded.
fn forward(
    ctx: &Ctx,
    shared: &Shared,
    down: &zenoh::pubsub::Publisher<'_>,
    inbox: &mut runtime::Inbox<Measurement>,
) -> Result<u64, ProcessError> {
    let run_id = ctx.endpoint.domain().run_id().get();
    let mut buf = Vec::with_capacity(envelope::SIZE + size_of::<Command>());
    let send = |buf: &[u8]| down.put(buf.to_vec()).wait().map_err(link_err);
    let control = |command: u32, t0_ns: u64, buf: &mut Vec<u8>| {
        let e = Envelope {
            kind: Kind::Control,
            seq: shared.next_seq(),
            a_ns: 0,
            b_ns: 0,
        };
        let c = RunControl {
            run_id,
            command,
            reserved: 0,
            t0_ns,
        };
        envelope::encode(&e, &c, buf);
        send(buf)
    };
    let schedule = frame::Schedule::of(&ctx.scenario);
    let t0 = ctx.wait_start()?;
    control(RunControl::START, t0, &mut buf)?;
    let slice = Duration::from_millis(20);
    let watchdog = ctx.watchdog();
    let mut frame = 0u64;
    let mut waiting = Instant::now();
    loop {
        if let Some(f) = shared.fault() {
            return Err(ProcessError::Link(f));
        }
        let deadline = ipc::clock::monotonic_ns() + slice.as_nanos() as u64;
        let Some(r) = inbox.next(frame, Some(deadline), watchdog)? else {
            if waiting.elapsed() > watchdog {
                return Err(WaitError::Watchdog {
                    what: "measurement".into(),
                    frame,
                    waited_s: waiting.elapsed().as_secs_f64(),
                }
                .into());
            }
            continue;
        };
        waiting = Instant::now();
        let m = r.sample;
        let k = m.header.frame;
        frame = k + 1;
        if !r.is_final() && !schedule.measurement_to_controller(k) {
            continue;
        }
        let e = Envelope {
            kind: Kind::Measurement,
            seq: shared.next_seq(),
            a_ns: 0,
            b_ns: 0,
        };
        envelope::encode(&e, &m, &mut buf);
        // The send time is taken last, so the round trip is the link's alone.
        shared.times.put(k, ipc::clock::monotonic_ns(), r.hop_ns());
        send(&buf)?;
        if r.is_final() {
            break;
        }
        shared.frames_sent.fetch_add(1, Ordering::Relaxed);
    }
    // Wait for the last command to come back, then for the launcher's STOP.
    let until = Instant::now() + watchdog;
    while !shared.done.load(Ordering::Acquire) {
        if let Some(f) = shared.fault() {
            return Err(ProcessError::Link(f));
        }
        if Instant::now() > until || runtime::signals::stop_requested() {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    ctx.wait_stop(Duration::from_secs(10))?;
    control(RunControl::STOP, 0, &mut buf)?;
    Ok(frame)
}

/// The receiving half: each command from the controller host, published here with the
/// link's timing; a controller host that leaves is a fault.
fn receive(
    shared: &Shared,
    up: &zcfg::FifoSub,
    alive: &zcfg::FifoSub,
    commands: &ipc::Pub<Command>,
    timing: &ipc::Pub<LinkTiming>,
) {
    let mut seq = Sequence::default();
    let mut last_frame = 0u64;
    while !shared.quitting() {
        let msg = match up.recv_timeout(Duration::from_millis(20)) {
            Ok(Some(m)) => m,
            Ok(None) => {
                if let Ok(Some(t)) = alive.try_recv()
                    && t.kind() == zenoh::sample::SampleKind::Delete
                    && !shared.done.load(Ordering::Acquire)
                {
                    shared.fail(format!(
                        "the controller host's link left after frame {last_frame} (killed, or the network is down)"
                    ));
                }
                continue;
            }
            Err(e) => {
                shared.fail(format!("receiving: {}", zcfg::msg(e)));
                return;
            }
        };
        let now = ipc::clock::monotonic_ns();
        let bytes = msg.payload().to_bytes();
        let decoded = envelope::decode(&bytes)
            .and_then(|(e, rest)| envelope::sample::<Command>(e.kind, rest).map(|c| (e, c)));
        let (e, mut c) = match decoded {
            Ok((e, c)) if e.kind == Kind::Command => (e, c),
            Ok((e, _)) => {
                shared.fail(format!("a {:?} message where commands come", e.kind));
                return;
            }
            Err(err) => {
                shared.fail(format!("a message from the controller host: {err}"));
                return;
            }
        };
        seq.saw(e.seq);
        shared.received.store(seq.received, Ordering::Relaxed);
        shared.gaps.store(seq.gaps, Ordering::Relaxed);
        let k = c.header.frame;
        last_frame = k;
        let (rtt_ns, hop_sensor_link_ns) = match shared.times.get(k) {
            Some((sent, hop)) => (now.saturating_sub(sent), hop),
            None => (0, 0),
        };
        let far_hop_in_ns = c.hop_in_ns;
        let far_compute_ns = c.compute_ns;
        // On this host the command's "controller" is the link: its hop in is sensor ->
        // link and its time the round trip (docs/wire.md).
        c.hop_in_ns = hop_sensor_link_ns;
        c.compute_ns = rtt_ns;
        let sim = c.header.sim_time_s;
        let fin = c.flags & flags::FINAL != 0;
        if let Err(err) = commands.send(c, k, sim) {
            shared.fail(err.to_string());
            return;
        }
        if fin {
            shared.done.store(true, Ordering::Release);
            continue;
        }
        shared.frames_received.fetch_add(1, Ordering::Relaxed);
        let t = LinkTiming {
            rtt_ns,
            far_ns: e.a_ns,
            far_hop_in_ns,
            far_compute_ns,
            far_hop_out_ns: e.b_ns,
            hop_sensor_link_ns,
            sent: shared.sent.load(Ordering::Relaxed),
            received: seq.received,
            gaps: seq.gaps,
            flags: c.flags & flags::FRESH,
            ..LinkTiming::default()
        };
        let _ = timing.send(t, k, sim);
    }
}
