//! `hil bench realtime`: the chain beside the floor under it, in one invocation. For each
//! load (none, or one the bench starts and stops: `stress-ng` CPU, memory or I/O workers,
//! `hackbench`), back to back: cyclictest at the plant's core, priority and rate (the
//! machine's timer), the bare iceoryx2 ring of the chain's shape (`cmd::ring`: the
//! transport), then the chain itself (the scenario in real time). Each row: the
//! percentiles of cyclictest's latency or the chain's turnaround, the chain's own plant
//! wake-up lateness beside cyclictest's, and the misses per 10^4 frames, every miss of the
//! chain attributed to a cause. `DIR/bench.json` holds the rows.
//!
//! The rows' latency histograms (1 us) are in `bench.json` too; `hil plot DIR` draws them
//! (`figures::bench`), as the bench does when it ends.

use crate::args::{RealtimeBenchArgs, RtLoad};
use crate::error::CliError;
use crate::summary::RunSummary;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};

pub use rundir::bench::{Bench, Row, RowKind};

impl RtLoad {
    fn name(self) -> &'static str {
        match self {
            RtLoad::None => "none",
            RtLoad::Cpu => "cpu",
            RtLoad::Memory => "memory",
            RtLoad::Io => "io",
            RtLoad::Hackbench => "hackbench",
        }
    }

    /// The load's command (run until killed), `None` for no load.
    fn command(self, dir: &Path) -> Option<Command> {
        let stress = |args: &[&str]| {
            let mut c = Command::new("stress-ng");
            c.args(args).arg("--quiet");
            c
        };
        match self {
            RtLoad::None => None,
            // One worker per CPU, SCHED_OTHER: what a busy host does beside the rig.
            RtLoad::Cpu => Some(stress(&["--cpu", "0"])),
            RtLoad::Memory => Some(stress(&["--vm", "0", "--vm-bytes", "25%"])),
            RtLoad::Io => {
                let mut c = stress(&["--hdd", "1", "--hdd-bytes", "256M", "--iomix", "1"]);
                c.arg("--temp-path").arg(dir);
                Some(c)
            }
            RtLoad::Hackbench => {
                let mut c = Command::new("sh");
                c.args(["-c", "while :; do hackbench -l 10000 >/dev/null 2>&1; done"]);
                Some(c)
            }
        }
    }
}

/// A load running in a process group of its own, killed with it on drop.
struct Load(Option<Child>);

impl Load {
    fn start(l: RtLoad, dir: &Path) -> Result<Self, CliError> {
        let Some(mut c) = l.command(dir) else {
            return Ok(Self(None));
        };
        use std::os::unix::process::CommandExt as _;
        c.process_group(0)
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        let child = c.spawn().map_err(|e| {
            CliError::failed(format!(
                "starting the {} load ({:?}): {e} (stress-ng and hackbench come from Debian's stress-ng and rt-tests; scripts/test.sh installs them)",
                l.name(),
                c.get_program()
            ))
        })?;
        // Let it reach its steady state.
        std::thread::sleep(std::time::Duration::from_millis(500));
        Ok(Self(Some(child)))
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            // SAFETY: signalling the process group this bench started.
            unsafe { libc::kill(-(c.id() as i32), libc::SIGKILL) };
            let _ = c.wait();
        }
    }
}

/// Percentiles of a histogram of whole microseconds (`counts[us]`, with `overflow`
/// samples beyond it at `max_us`).
fn percentiles(counts: &[u64], overflow: u64, max_us: f64) -> (f64, f64, f64, u64) {
    let n: u64 = counts.iter().sum::<u64>() + overflow;
    let at = |q: f64| {
        let rank = ((n as f64) * q).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (us, c) in counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return us as f64;
            }
        }
        max_us
    };
    (at(0.5), at(0.99), at(0.999), n)
}

/// cyclictest at `core`/`prio`, one thread at `period_us` for `seconds`, its histogram at
/// 1 us resolution; on the chain's terms for idle states too (cyclictest holds
/// `/dev/cpu_dma_latency` at 0 unless `--laptop`, the chain with `cpu_idle = "poll"`).
fn cyclictest(
    load: &str,
    rt: &scenario::RealtimeSettings,
    period_us: u64,
    seconds: f64,
    budget_us: f64,
) -> Result<Row, CliError> {
    let (core, prio) = (rt.cores.plant, rt.fifo_priority.plant);
    let mut c = Command::new("cyclictest");
    if rt.cpu_idle == scenario::CpuIdle::Os {
        c.arg("--laptop");
    }
    c.args(["-q", "-m", "-t1", "-h", "20000"])
        .arg(format!("-i{period_us}"))
        .arg(format!(
            "-l{}",
            (seconds * 1e6 / period_us as f64).round() as u64
        ));
    if let Some(p) = prio {
        c.arg(format!("-p{p}"));
    }
    if let Some(k) = core {
        c.arg(format!("-a{k}"));
    }
    let o = c.output().map_err(|e| {
        CliError::failed(format!(
            "cyclictest: {e} (Debian's rt-tests; scripts/test.sh installs it)"
        ))
    })?;
    if !o.status.success() {
        return Err(CliError::failed(format!(
            "cyclictest failed ({}): {}",
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        )));
    }
    let text = String::from_utf8_lossy(&o.stdout);
    let mut counts = vec![0u64; 20000];
    let (mut overflow, mut max_us) = (0u64, 0.0f64);
    for line in text.lines() {
        if let Some(v) = line.strip_prefix("# Max Latencies:") {
            max_us = v.trim().parse().unwrap_or(0.0);
        } else if let Some(v) = line.strip_prefix("# Histogram Overflows:") {
            overflow = v.trim().parse().unwrap_or(0);
        } else if !line.starts_with('#') {
            let mut f = line.split_whitespace();
            if let (Some(us), Some(n)) = (f.next(), f.next())
                && let (Ok(us), Ok(n)) = (us.parse::<usize>(), n.parse::<u64>())
                && us < counts.len()
            {
                counts[us] = n;
            }
        }
    }
    let (p50, p99, p999, n) = percentiles(&counts, overflow, max_us);
    if n == 0 {
        return Err(CliError::failed(format!(
            "cyclictest printed no histogram: {}",
            text.lines().take(5).collect::<Vec<_>>().join(" | ")
        )));
    }
    let late: u64 = counts
        .iter()
        .enumerate()
        .filter(|(us, _)| *us as f64 > budget_us)
        .map(|(_, c)| c)
        .sum::<u64>()
        + overflow;
    let mut histogram_us: Vec<[u64; 2]> = counts
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0)
        .map(|(us, c)| [us as u64, *c])
        .collect();
    if overflow > 0 {
        // Beyond the histogram's range: at the maximum, as the percentiles put them.
        histogram_us.push([max_us as u64, overflow]);
    }
    Ok(Row {
        load: load.into(),
        kind: RowKind::Cyclictest,
        p50_us: p50,
        p99_us: p99,
        p999_us: p999,
        max_us,
        misses_per_10k: late as f64 * 1e4 / n as f64,
        samples: n,
        wake_late_p99_us: None,
        misses_attributed: None,
        status: None,
        run: None,
        histogram_us,
    })
}

/// The bare ring (`cmd::ring`): four `hil bench ring-node` processes with the chain's
/// samples, QoS, wake-ups, cores and priorities, no models, for `seconds`.
fn ring(
    a: &RealtimeBenchArgs,
    s: &scenario::Scenario,
    load: &str,
    dir: &Path,
) -> Result<Row, CliError> {
    use crate::args::{RingNodeArgs, RingRole};
    let exe = std::env::current_exe().map_err(CliError::failed)?;
    let run_id = ipc::RunId::new(ipc::clock::monotonic_ns() | 1);
    let domain = ipc::RunDomain::new(run_id, &a.ipc_base).map_err(CliError::error)?;
    let _lock = domain.lock().map_err(CliError::error)?;
    let rt = &s.pipeline.realtime;
    let period_ns = (1e9 / s.rates.base_rate_hz).round() as u64;
    let budget_ns = period_ns - (s.pipeline.plant_budget_us * 1e3).round() as u64;
    let frames = (a.seconds * s.rates.base_rate_hz).round() as u64;
    let result = dir.join(format!("ring-{load}.json"));
    let mut children = Vec::new();
    let spawn = |role: RingRole, p: scenario::Process| {
        let args = RingNodeArgs {
            role,
            run_id,
            frames,
            period_ns,
            t0_ns: 0,
            budget_ns,
            core: rt.cores.get(p),
            priority: rt.fifo_priority.get(p),
            poll_idle: rt.cpu_idle == scenario::CpuIdle::Poll,
            out: (role == RingRole::Plant).then(|| result.clone()),
            ipc_base: a.ipc_base.clone(),
        };
        Command::new(&exe)
            .args(args.to_args())
            .stdout(Stdio::null())
            .spawn()
            .map_err(|e| CliError::failed(format!("starting a ring node: {e}")))
    };
    let run = (|| {
        for (role, p) in [
            (RingRole::Sensor, scenario::Process::Sensor),
            (RingRole::Controller, scenario::Process::Controller),
            (RingRole::Actuator, scenario::Process::Actuator),
        ] {
            children.push(spawn(role, p)?);
        }
        let mut master = spawn(RingRole::Plant, scenario::Process::Plant)?;
        let st = master.wait().map_err(CliError::failed)?;
        if !st.success() {
            return Err(CliError::failed(format!(
                "the ring's master ended with {st}"
            )));
        }
        let text = std::fs::read_to_string(&result)
            .map_err(|e| CliError::failed(format!("{}: {e}", result.display())))?;
        serde_json::from_str::<crate::cmd::ring::RingResult>(&text)
            .map_err(|e| CliError::failed(format!("{}: {e}", result.display())))
    })();
    // The forwarders end on the master's last sample; any still there after 5 s is stopped.
    let until = std::time::Instant::now() + std::time::Duration::from_secs(5);
    for c in children.iter_mut() {
        while c.try_wait().ok().flatten().is_none() && std::time::Instant::now() < until {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        let _ = c.kill();
        let _ = c.wait();
    }
    domain.remove_all();
    let r = run?;
    let us = |ns: u64| ns as f64 / 1e3;
    Ok(Row {
        load: load.into(),
        kind: RowKind::Ring,
        p50_us: us(r.turnaround_ns.p50),
        p99_us: us(r.turnaround_ns.p99),
        p999_us: us(r.turnaround_ns.p999),
        max_us: us(r.turnaround_ns.max),
        misses_per_10k: r.misses as f64 * 1e4 / r.frames.max(1) as f64,
        samples: r.turnaround_ns.count,
        wake_late_p99_us: Some(us(r.wake_late_ns.p99)),
        misses_attributed: None,
        status: Some(format!(
            "{} of {} misses woke late",
            r.woke_late_misses, r.misses
        )),
        run: Some(result),
        histogram_us: r.turnaround_us,
    })
}

/// The chain: `hil run` of the scenario in real time for `seconds`, a miss budget it
/// cannot exhaust (the bench counts misses; it does not fail on them).
fn chain(a: &RealtimeBenchArgs, load: &str, dir: &Path) -> Result<Row, CliError> {
    let out = dir.join(format!("chain-{load}"));
    let exe = std::env::current_exe().map_err(CliError::failed)?;
    let o = Command::new(exe)
        .args([
            "run",
            "--scenario",
            &a.scenario,
            "--mode",
            "realtime",
            "--no-record",
        ])
        // The bench measures a stalled chain; it does not stop it.
        .args(a.set.iter().flat_map(|o| ["--set", o.as_str()]))
        .args([
            "--set",
            "pipeline.abort_after_consecutive_misses=1000000000",
        ])
        .arg("--duration")
        .arg(a.seconds.to_string())
        .args(["--max-misses", "1000000000", "--out"])
        .arg(&out)
        .arg("--ipc-base")
        .arg(&a.ipc_base)
        .stdout(Stdio::null())
        .output()
        .map_err(|e| CliError::failed(format!("starting hil run: {e}")))?;
    let summary: RunSummary = crate::summary::read(&out.join("summary.json")).map_err(|e| {
        CliError::failed(format!(
            "the chain's run under load {load} left no summary ({e}): {}",
            String::from_utf8_lossy(&o.stderr).trim()
        ))
    })?;
    // A run that did not complete is a row too (its figures up to where it stopped),
    // with the reason: under load is where that happens.
    let status = if summary.status == crate::launcher::Status::Completed {
        "completed".to_string()
    } else {
        format!(
            "{:?}: {}",
            summary.status,
            summary.reason.clone().unwrap_or_default()
        )
        .to_lowercase()
    };
    let none = latency::Percentiles::default();
    let t = summary.latency_ns.get("turnaround").unwrap_or(&none);
    let us = |ns: u64| ns as f64 / 1e3;
    let causes: u64 = summary.deadline.causes.values().sum();
    // The whole run's turnaround from its interval log, the run's own record of it.
    let log = out.join("latency").join("turnaround.hlog");
    let mut whole = latency::histogram();
    for i in latency::read_log(&log).map_err(CliError::failed)? {
        whole
            .add(&i.histogram)
            .map_err(|e| CliError::failed(format!("{}: {e:?}", log.display())))?;
    }
    Ok(Row {
        load: load.into(),
        kind: RowKind::Chain,
        p50_us: us(t.p50),
        p99_us: us(t.p99),
        p999_us: us(t.p999),
        max_us: us(t.max),
        misses_per_10k: summary.deadline.misses as f64 * 1e4 / summary.frames.max(1) as f64,
        samples: t.count,
        wake_late_p99_us: summary.latency_ns.get("wake_late_plant").map(|w| us(w.p99)),
        misses_attributed: Some(causes == summary.deadline.misses),
        status: Some(status),
        run: Some(out),
        histogram_us: latency::microsecond_counts(&whole),
    })
}

/// `hil bench realtime`.
pub fn realtime(a: &RealtimeBenchArgs) -> Result<ExitCode, CliError> {
    if !(a.seconds >= 0.5 && a.seconds <= 86_400.0) {
        return Err(CliError::usage(format!(
            "--seconds {}: allowed range [0.5, 86400]",
            a.seconds
        )));
    }
    let overrides = crate::prepare::overrides(&a.set)?;
    let s = scenario::resolve(&scenario::Source::Builtin(a.scenario.clone()), &overrides)
        .map_err(|e| CliError::usage(e.to_string()))?;
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/bench-realtime"));
    std::fs::create_dir_all(&dir)
        .map_err(|e| CliError::failed(format!("creating {}: {e}", dir.display())))?;
    let period_us = (1e6 / s.rates.base_rate_hz).round() as u64;
    let budget_us = period_us as f64 - s.pipeline.plant_budget_us;
    let mut rows = Vec::new();
    runtime::say!(
        "{:<10} {:<11} {:>9} {:>9} {:>9} {:>9} {:>11} {:>14}",
        "load",
        "row",
        "p50 [us]",
        "p99",
        "p99.9",
        "max",
        "misses/1e4",
        "wake p99 [us]"
    );
    for &l in &a.load {
        let load = Load::start(l, &dir)?;
        for kind in RowKind::ALL {
            let r = match kind {
                RowKind::Cyclictest => cyclictest(
                    l.name(),
                    &s.pipeline.realtime,
                    period_us,
                    a.seconds,
                    budget_us,
                )?,
                RowKind::Ring => ring(a, &s, l.name(), &dir)?,
                RowKind::Chain => chain(a, l.name(), &dir)?,
            };
            runtime::say!(
                "{:<10} {:<11} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>11.2} {:>14}",
                r.load,
                r.kind.name(),
                r.p50_us,
                r.p99_us,
                r.p999_us,
                r.max_us,
                r.misses_per_10k,
                match (r.kind, r.wake_late_p99_us) {
                    (RowKind::Cyclictest, _) => format!("{:.1}", r.p99_us),
                    (_, Some(w)) => format!("{w:.1}"),
                    _ => "-".into(),
                }
            );
            if let Some(st) = r
                .status
                .as_deref()
                .filter(|s| r.kind == RowKind::Chain && *s != "completed")
            {
                runtime::say!("  the chain under {}: {st}", r.load);
            }
            rows.push(r);
        }
        drop(load);
    }
    for l in &a.load {
        let of = |k: RowKind| rows.iter().find(|r| r.load == l.name() && r.kind == k);
        if let (Some(c), Some(ring), Some(ch)) = (
            of(RowKind::Cyclictest),
            of(RowKind::Ring),
            of(RowKind::Chain),
        ) {
            runtime::say!(
                "{}: turnaround p99 chain / ring {:.2} ({:.1} / {:.1} us); ring / cyclictest p99 {:.2} ({:.1} / {:.1} us)",
                l.name(),
                ch.p99_us / ring.p99_us.max(1e-3),
                ch.p99_us,
                ring.p99_us,
                ring.p99_us / c.p99_us.max(1.0),
                ring.p99_us,
                c.p99_us
            );
        }
        if let (Some(c), Some(ch)) = (of(RowKind::Cyclictest), of(RowKind::Chain)) {
            runtime::say!(
                "{}: the chain's plant wakes {} its p99 late against cyclictest's {:.1} us ({}x); turnaround p99 {:.1} us; misses attributed: {}",
                l.name(),
                ch.wake_late_p99_us
                    .map_or_else(|| "-".into(), |w| format!("{w:.1} us")),
                c.p99_us,
                ch.wake_late_p99_us
                    .map_or_else(|| "-".into(), |w| format!("{:.2}", w / c.p99_us.max(1.0))),
                ch.p99_us,
                ch.misses_attributed.unwrap_or(false)
            );
        }
    }
    let bench = Bench {
        seconds: a.seconds,
        scenario: s.name.clone(),
        set: a.set.clone(),
        rate_hz: s.rates.base_rate_hz,
        core: s.pipeline.realtime.cores.plant,
        priority: s.pipeline.realtime.fifo_priority.plant,
        cpu_idle: s.pipeline.realtime.cpu_idle,
        rows,
        machine: crate::doctor::machine_facts(),
    };
    let path = dir.join(Bench::FILE);
    crate::prepare::write_json(&path, &bench)?;
    runtime::say!("wrote {}", path.display());
    crate::cmd::plot::draw_bench(&dir, None, crate::args::PlotFormat::Both)?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_microsecond_histogram() {
        let mut counts = vec![0u64; 100];
        counts[5] = 990;
        counts[50] = 9;
        let (p50, p99, p999, n) = percentiles(&counts, 1, 700.0);
        assert_eq!((p50, p99, n), (5.0, 5.0, 1000));
        assert_eq!(p999, 50.0);
        let (_, _, p, _) = percentiles(&counts, 5, 700.0);
        assert_eq!(p, 700.0, "overflowed samples sit at the max");
    }
}
