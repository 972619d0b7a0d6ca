//! `hil bench transport`: round trip and one-way latency of the project's `ipc` layer
//! between two processes (event wake-ups vs busy polling, pinned vs unpinned), against a
//! Unix-socket ping-pong of the same payload measured in the same run.
//!
//! This process is the ping side; it starts a copy of itself (`hil bench pong`) as the
//! other. One-way latency is receive time minus the header's publish time, on the same
//! CLOCK_MONOTONIC, exactly as the pipeline measures its hops.

use crate::args::{PongArgs, Transport, TransportBenchArgs};
use crate::error::CliError;
use ipc::{Delivery, Endpoint, PlantState, RunDomain, Topic, clock};
use latency::{Percentiles, histogram as hist};
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Command, ExitCode, Stdio};
use std::time::Duration;

const PAYLOAD: usize = std::mem::size_of::<PlantState>();

fn pin(core: Option<usize>) {
    if let Some(c) = core {
        let _ = runtime::sched::pin(c);
    }
}

/// The pong side: echo every ping, stamping the one-way latency into the reply.
pub fn pong(a: &PongArgs) -> Result<ExitCode, CliError> {
    pin(a.core);
    let fail = |e: String| CliError::Failed(anyhow::anyhow!(e));
    match a.transport {
        Transport::Socket => {
            let mut s =
                UnixStream::connect(&a.socket).map_err(|e| fail(format!("connect: {e}")))?;
            let mut buf = [0u8; PAYLOAD];
            while s.read_exact(&mut buf).is_ok() {
                let recv = clock::monotonic_ns();
                let sent = u64::from_le_bytes(buf[..8].try_into().unwrap_or_default());
                buf[8..16].copy_from_slice(&recv.saturating_sub(sent).to_le_bytes());
                buf[..8].copy_from_slice(&clock::monotonic_ns().to_le_bytes());
                if s.write_all(&buf).is_err() {
                    break;
                }
            }
        }
        t => {
            let domain = RunDomain::new(a.run_id, &a.ipc_base).map_err(CliError::error)?;
            let wake = t.wakeup();
            let ep = Endpoint::open(&domain, "bench-pong", Delivery::DropOldest, wake)
                .map_err(CliError::error)?;
            let sub = ep
                .subscriber::<PlantState>(Topic::BenchPing, 16)
                .map_err(CliError::error)?;
            let publisher = ep
                .publisher::<PlantState>(Topic::BenchPong)
                .map_err(CliError::error)?;
            let idle = std::time::Instant::now();
            let mut last = idle;
            loop {
                match sub.try_recv().map_err(CliError::error)? {
                    Some(mut s) => {
                        let recv = clock::monotonic_ns();
                        s.hop_in_prev_ns = recv.saturating_sub(s.header.publish_ns);
                        if s.header.frame == u64::MAX {
                            break;
                        }
                        publisher
                            .send(s, s.header.frame, 0.0)
                            .map_err(CliError::error)?;
                        last = std::time::Instant::now();
                    }
                    None => {
                        if last.elapsed() > Duration::from_secs(10) {
                            break;
                        }
                        if t != Transport::Poll {
                            sub.wait(Duration::from_millis(50))
                                .map_err(CliError::error)?;
                        } else {
                            std::hint::spin_loop();
                        }
                    }
                }
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

struct Row {
    name: String,
    rtt: Percentiles,
    one_way: Percentiles,
}

fn run_row(a: &TransportBenchArgs, t: Transport, pinned: bool) -> Result<Row, CliError> {
    let (ping_core, pong_core) = if pinned {
        (Some(0), Some(1))
    } else {
        (None, None)
    };
    let exe = std::env::current_exe().map_err(CliError::error)?;
    let run_id = ipc::RunId::new(clock::monotonic_ns() | 1);
    let sock = std::env::temp_dir().join(format!("hil-bench-{}-{run_id}.sock", std::process::id()));
    let listener = if t == Transport::Socket {
        Some(UnixListener::bind(&sock).map_err(|e| fail(format!("bind {}: {e}", sock.display())))?)
    } else {
        None
    };
    let pong = PongArgs {
        transport: t,
        run_id,
        socket: sock.clone(),
        core: pong_core,
        ipc_base: a.ipc_base.clone(),
    };
    let mut cmd = Command::new(exe);
    cmd.args(pong.to_args()).stdout(Stdio::null());
    let mut child = cmd
        .spawn()
        .map_err(|e| fail(format!("starting the pong process: {e}")))?;
    // Pin only this thread; unpin after the row so the next row starts free.
    let saved = runtime::sched::allowed_cores();
    pin(ping_core);
    let mut rtt = hist();
    let mut one = hist();
    let total = a.warmup + a.samples;
    let mut h = [&mut rtt, &mut one];
    let result = match (&listener, t) {
        (Some(l), Transport::Socket) => ping_socket(l, a.warmup, total, &mut h),
        (_, Transport::Socket) => Ok(()),
        _ => ping_ipc(a, run_id, t, total, &mut h).map(|()| {
            let _ = child.wait();
        }),
    };
    runtime::sched::set_affinity(&saved);
    drop(listener);
    let _ = std::fs::remove_file(&sock);
    let _ = child.kill();
    let _ = child.wait();
    result?;
    let name = format!(
        "{} {}",
        match t {
            Transport::Event => "ipc, event wake-up",
            Transport::Futex => "ipc, futex wake-up",
            Transport::Poll => "ipc, busy polling",
            Transport::Socket => "unix socket (baseline)",
        },
        if pinned { "pinned 0,1" } else { "unpinned" }
    );
    Ok(Row {
        name,
        rtt: Percentiles::of(&rtt),
        one_way: Percentiles::of(&one),
    })
}

fn fail(e: impl std::fmt::Display) -> CliError {
    CliError::failed(e)
}

/// The socket baseline's ping side: `total` round trips, the last `total - warmup`
/// recorded into `h` (round trip, one way).
fn ping_socket(
    l: &UnixListener,
    warmup: usize,
    total: usize,
    h: &mut [&mut latency::Histogram<u64>; 2],
) -> Result<(), CliError> {
    let (mut s, _) = l.accept().map_err(|e| fail(format!("accept: {e}")))?;
    let mut buf = [0u8; PAYLOAD];
    for i in 0..total {
        let sent = clock::monotonic_ns();
        buf[..8].copy_from_slice(&sent.to_le_bytes());
        s.write_all(&buf).map_err(fail)?;
        s.read_exact(&mut buf).map_err(fail)?;
        let back = clock::monotonic_ns();
        if i >= warmup {
            h[0].saturating_record((back - sent).max(1));
            let ow = u64::from_le_bytes(buf[8..16].try_into().unwrap_or_default());
            h[1].saturating_record(ow.max(1));
        }
    }
    Ok(())
}

/// The ipc rows' ping side, over the project's own ports in a domain of their own.
fn ping_ipc(
    a: &TransportBenchArgs,
    run_id: ipc::RunId,
    t: Transport,
    total: usize,
    h: &mut [&mut latency::Histogram<u64>; 2],
) -> Result<(), CliError> {
    let domain = RunDomain::new(run_id, &a.ipc_base).map_err(fail)?;
    let _lock = domain.lock().map_err(fail)?;
    let wake = t.wakeup();
    let result = (|| {
        let ep = Endpoint::open(&domain, "bench-ping", Delivery::DropOldest, wake).map_err(fail)?;
        let publisher = ep.publisher::<PlantState>(Topic::BenchPing).map_err(fail)?;
        let sub = ep
            .subscriber::<PlantState>(Topic::BenchPong, 16)
            .map_err(fail)?;
        let until = std::time::Instant::now() + Duration::from_secs(10);
        while publisher.connections().1 < 1 || sub.connections().0 < 1 {
            if std::time::Instant::now() > until {
                return Err(fail("the pong process did not connect"));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        for i in 0..total {
            let sent = publisher
                .send(PlantState::default(), i as u64, 0.0)
                .map_err(fail)?;
            let reply = loop {
                if let Some(r) = sub.try_recv().map_err(fail)? {
                    break r;
                }
                if t != Transport::Poll {
                    sub.wait(Duration::from_millis(100)).map_err(fail)?;
                } else {
                    std::hint::spin_loop();
                }
            };
            let back = clock::monotonic_ns();
            if i >= a.warmup {
                h[0].saturating_record((back - sent).max(1));
                h[1].saturating_record(reply.hop_in_prev_ns.max(1));
            }
        }
        let _ = publisher.send(PlantState::default(), u64::MAX, 0.0);
        Ok(())
    })();
    domain.remove_all();
    result
}

/// `hil bench transport`.
pub fn transport(a: &TransportBenchArgs) -> Result<ExitCode, CliError> {
    if a.samples == 0 {
        return Err(CliError::Usage("--samples: must be at least 1".into()));
    }
    let cores = runtime::sched::allowed_cores().len();
    let mut rows = Vec::new();
    for pinned in [false, true] {
        if pinned && cores < 2 {
            runtime::say!("(pinned rows skipped: only {cores} core available)");
            continue;
        }
        for t in [
            Transport::Socket,
            Transport::Event,
            Transport::Futex,
            Transport::Poll,
        ] {
            rows.push((t, pinned, run_row(a, t, pinned)?));
        }
    }
    runtime::say!(
        "hil bench transport: {} round trips per row after {} warm-up, {PAYLOAD}-byte payload, two processes",
        a.samples,
        a.warmup
    );
    runtime::say!(
        "{:<36} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} | {:>8} {:>8} | {:>9}",
        "round trip [us]",
        "p50",
        "p90",
        "p99",
        "p99.9",
        "p99.99",
        "max",
        "1way p50",
        "1way p99",
        "p50/base"
    );
    let us = |v: u64| v as f64 / 1e3;
    for (t, pinned, r) in &rows {
        let base = rows
            .iter()
            .find(|(bt, bp, _)| *bt == Transport::Socket && bp == pinned)
            .map(|(_, _, b)| b.rtt.p50)
            .unwrap_or(r.rtt.p50);
        let _ = t;
        runtime::say!(
            "{:<36} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>9.1} {:>9.1} | {:>8.1} {:>8.1} | {:>9.2}",
            r.name,
            us(r.rtt.p50),
            us(r.rtt.p90),
            us(r.rtt.p99),
            us(r.rtt.p999),
            us(r.rtt.p9999),
            us(r.rtt.max),
            us(r.one_way.p50),
            us(r.one_way.p99),
            r.rtt.p50 as f64 / base as f64
        );
    }
    Ok(ExitCode::SUCCESS)
}
