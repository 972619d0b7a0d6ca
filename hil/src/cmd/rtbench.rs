//! `hil bench realtime`: the chain beside the floor under it, in one invocation. For each
//! load (none, or one the bench starts and stops: `stress-ng` CPU, memory or I/O workers,
//! `hackbench`), in turns (`--slices`): cyclictest at the plant's core, priority and rate
//! (the machine's timer), the bare iceoryx2 ring of the chain's shape (`cmd::ring`: the
//! transport), then the chain itself (the scenario in real time), and again, each row its
//! slices added. Each row: the percentiles of cyclictest's latency or the chain's
//! turnaround, the chain's own plant wake-up lateness beside cyclictest's, and the misses
//! per 10^4 frames, every miss of the chain attributed to a cause. `DIR/bench.json` holds
//! the rows.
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

/// Percentiles p50, p99, p99.9 and the sample count of a histogram at 1 us (`[us, count]`,
/// ascending): nearest rank, as cyclictest's own.
fn percentiles(h: &[[u64; 2]]) -> (f64, f64, f64, u64) {
    let n: u64 = h.iter().map(|b| b[1]).sum();
    let at = |q: f64| {
        let rank = ((n as f64) * q).ceil().max(1.0) as u64;
        let mut seen = 0;
        for &[us, c] in h {
            seen += c;
            if seen >= rank {
                return us as f64;
            }
        }
        h.last().map_or(0.0, |b| b[0] as f64)
    };
    (at(0.5), at(0.99), at(0.999), n)
}

/// Histograms at 1 us added bin by bin, ascending.
fn add_histograms<'a>(hs: impl Iterator<Item = &'a [[u64; 2]]>) -> Vec<[u64; 2]> {
    let mut sum = std::collections::BTreeMap::<u64, u64>::new();
    for h in hs {
        for &[us, c] in h {
            *sum.entry(us).or_default() += c;
        }
    }
    sum.into_iter().map(|(us, c)| [us, c]).collect()
}

/// What one slice of a row measured: what [`merge`] adds up into the row.
struct Part {
    load: &'static str,
    kind: RowKind,
    /// The latency histogram at 1 us (`Row::histogram_us`).
    histogram_us: Vec<[u64; 2]>,
    /// Largest latency [us] (exact; the histogram's top bin is floored).
    max_us: f64,
    /// Frames (cyclictest: wake-ups) late and in all.
    misses: u64,
    frames: u64,
    /// The master's wake-up lateness at 1 us (the ring and the chain).
    wake_late_us: Vec<[u64; 2]>,
    /// The ring: misses its master woke late for.
    woke_late_misses: u64,
    /// The chain: every miss has a cause.
    attributed: bool,
    /// The chain: how and why its run ended early (`None`: completed).
    ended_early: Option<String>,
    /// The chain's run directory or the ring's result file.
    run: Option<PathBuf>,
    /// The chain: each stage's step time [ns] ([`STAGES`] order; the controller's on its
    /// controller frames only).
    compute: Vec<latency::Histogram<u64>>,
}

/// The chain's stages, as `compute_<stage>` in a run's latency logs.
const STAGES: [&str; 4] = ["plant", "sensor", "controller", "actuator"];

/// Median, least and largest of the per-turn ratios `a[i] / b[i]` (`None` without turns).
fn per_turn(a: &[f64], b: &[f64]) -> Option<(f64, f64, f64)> {
    let mut r: Vec<f64> = a.iter().zip(b).map(|(x, y)| x / y.max(1e-3)).collect();
    if r.len() < 2 || a.len() != b.len() {
        return None;
    }
    r.sort_by(f64::total_cmp);
    let n = r.len();
    let median = if n % 2 == 1 {
        r[n / 2]
    } else {
        (r[n / 2 - 1] + r[n / 2]) / 2.0
    };
    Some((median, r[0], r[n - 1]))
}

/// A row of its slices: histograms added and the percentiles of the sum, the largest
/// maximum, misses over all frames; the chain's misses attributed when every slice's were.
fn merge(parts: Vec<Part>) -> Option<Row> {
    let first = parts.first()?;
    let kind = first.kind;
    let histogram_us = add_histograms(parts.iter().map(|p| p.histogram_us.as_slice()));
    let (p50_us, p99_us, p999_us, samples) = percentiles(&histogram_us);
    let wake = add_histograms(parts.iter().map(|p| p.wake_late_us.as_slice()));
    let misses: u64 = parts.iter().map(|p| p.misses).sum();
    let frames: u64 = parts.iter().map(|p| p.frames).sum();
    let status = match kind {
        RowKind::Cyclictest => None,
        RowKind::Ring => Some(format!(
            "{} of {misses} misses woke late",
            parts.iter().map(|p| p.woke_late_misses).sum::<u64>()
        )),
        RowKind::Chain => Some(
            parts
                .iter()
                .enumerate()
                .find_map(|(i, p)| {
                    let st = p.ended_early.as_ref()?;
                    Some(format!("slice {}: {st}", i + 1))
                })
                .unwrap_or_else(|| "completed".into()),
        ),
    };
    let slice_runs: Vec<PathBuf> = parts.iter().filter_map(|p| p.run.clone()).collect();
    // Each stage's step time over the slices: what the chain does that the ring does not.
    let (mut compute_p50_us, mut compute_p99_us) = (
        std::collections::BTreeMap::new(),
        std::collections::BTreeMap::new(),
    );
    for (i, stage) in STAGES.iter().enumerate() {
        let mut h = latency::histogram();
        for p in &parts {
            if let Some(x) = p.compute.get(i) {
                // Same bounds and precision (`latency::histogram`): the add cannot fail.
                let _ = h.add(x);
            }
        }
        if !h.is_empty() {
            let us = |q: f64| (h.value_at_quantile(q) as f64 / 10.0).round() / 100.0;
            compute_p50_us.insert((*stage).to_string(), us(0.5));
            compute_p99_us.insert((*stage).to_string(), us(0.99));
        }
    }
    Some(Row {
        load: first.load.into(),
        kind,
        p50_us,
        p99_us,
        p999_us,
        max_us: parts.iter().map(|p| p.max_us).fold(0.0, f64::max),
        misses_per_10k: misses as f64 * 1e4 / frames.max(1) as f64,
        samples,
        wake_late_p99_us: (kind != RowKind::Cyclictest).then(|| percentiles(&wake).1),
        misses_attributed: (kind == RowKind::Chain).then(|| parts.iter().all(|p| p.attributed)),
        status,
        run: slice_runs.first().cloned(),
        slices: parts.len() as u32,
        slice_runs: if parts.len() > 1 {
            slice_runs
        } else {
            Vec::new()
        },
        slice_p99_us: if parts.len() > 1 {
            parts
                .iter()
                .map(|p| percentiles(&p.histogram_us).1)
                .collect()
        } else {
            Vec::new()
        },
        histogram_us,
        compute_p50_us,
        compute_p99_us,
    })
}

/// For a cyclictest or ring row, the idle terms of the chain's run: its cores kept polling
/// as its launcher keeps them (`runtime::sched::keep_cores_polling`); `spun` gets the
/// cores, a spinner that cannot start is said once per row.
fn keep_polling(
    s: &scenario::Scenario,
    spun: &mut Vec<usize>,
) -> Option<runtime::sched::IdleSpinners> {
    let rt = &s.pipeline.realtime;
    let (spinners, warning) = runtime::sched::keep_cores_polling(rt.cpu_idle, &rt.chain_cores());
    if let Some(w) = warning {
        runtime::say!("warning: {w}");
    }
    if let Some(sp) = &spinners {
        *spun = sp.cores().to_vec();
    }
    spinners
}

/// cyclictest at `core`/`prio`, one thread at `period_us` for `seconds`, its histogram at
/// 1 us resolution; on the chain's terms for idle states too (cyclictest holds
/// `/dev/cpu_dma_latency` at 0 unless `--laptop`, the chain with `cpu_idle = "poll"`).
fn cyclictest(
    load: &'static str,
    rt: &scenario::RealtimeSettings,
    period_us: u64,
    seconds: f64,
    budget_us: f64,
) -> Result<Part, CliError> {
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
    let n: u64 = histogram_us.iter().map(|b| b[1]).sum();
    if n == 0 {
        return Err(CliError::failed(format!(
            "cyclictest printed no histogram: {}",
            text.lines().take(5).collect::<Vec<_>>().join(" | ")
        )));
    }
    Ok(Part {
        load,
        kind: RowKind::Cyclictest,
        histogram_us,
        max_us,
        misses: late,
        frames: n,
        wake_late_us: Vec::new(),
        woke_late_misses: 0,
        attributed: true,
        ended_early: None,
        run: None,
        compute: Vec::new(),
    })
}

/// The bare ring (`cmd::ring`): four `hil bench ring-node` processes with the chain's
/// samples, QoS, wake-ups, cores and priorities, no models, for `seconds`.
fn ring(
    a: &RealtimeBenchArgs,
    s: &scenario::Scenario,
    slice: &Slice,
    dir: &Path,
) -> Result<Part, CliError> {
    use crate::args::{RingNodeArgs, RingRole};
    let exe = std::env::current_exe().map_err(CliError::failed)?;
    let run_id = ipc::RunId::new(ipc::clock::monotonic_ns() | 1);
    let domain = ipc::RunDomain::new(run_id, &a.ipc_base).map_err(CliError::error)?;
    let _lock = domain.lock().map_err(CliError::error)?;
    let rt = &s.pipeline.realtime;
    let period_ns = (1e9 / s.rates.base_rate_hz).round() as u64;
    let budget_ns = period_ns - (s.pipeline.plant_budget_us * 1e3).round() as u64;
    let frames = (slice.seconds * s.rates.base_rate_hz).round() as u64;
    let result = dir.join(format!("ring-{}.json", slice.tag));
    let load = slice.load;
    // The chain's wake-up (the same in either mode).
    let chain_wakes_with_futex = s.pipeline.wait_strategy() == scenario::WaitStrategy::Futex;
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
            futex: chain_wakes_with_futex,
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
    Ok(Part {
        load,
        kind: RowKind::Ring,
        histogram_us: r.turnaround_us,
        max_us: r.turnaround_ns.max as f64 / 1e3,
        misses: r.misses,
        frames: r.frames,
        wake_late_us: r.wake_late_us,
        woke_late_misses: r.woke_late_misses,
        attributed: true,
        ended_early: None,
        run: Some(result),
        compute: Vec::new(),
    })
}

/// The chain: `hil run` of the scenario in real time for `seconds`, a miss budget it
/// cannot exhaust (the bench counts misses; it does not fail on them).
fn chain(a: &RealtimeBenchArgs, slice: &Slice, dir: &Path) -> Result<Part, CliError> {
    let out = dir.join(format!("chain-{}", slice.tag));
    let load = slice.load;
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
        .arg(slice.seconds.to_string())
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
    let ended_early = (summary.status != crate::launcher::Status::Completed).then(|| {
        format!(
            "{:?}: {}",
            summary.status,
            summary.reason.clone().unwrap_or_default()
        )
        .to_lowercase()
    });
    let max_us = summary
        .latency_ns
        .get("turnaround")
        .map_or(0.0, |t| t.max as f64 / 1e3);
    let causes: u64 = summary.deadline.causes.values().sum();
    // The whole run's turnaround and wake-up lateness from their interval logs, the run's
    // own record of them.
    let hlog = |name: &str| out.join("latency").join(format!("{name}.hlog"));
    let log_of = |name: &str| -> Result<latency::Histogram<u64>, CliError> {
        let log = hlog(name);
        let mut h = latency::histogram();
        for i in latency::read_log(&log).map_err(CliError::failed)? {
            h.add(&i.histogram)
                .map_err(|e| CliError::failed(format!("{}: {e:?}", log.display())))?;
        }
        Ok(h)
    };
    let whole = |name: &str| log_of(name).map(|h| latency::microsecond_counts(&h));
    // A stage that never stepped (a run ended early) has no log: nothing to add.
    let compute = STAGES
        .iter()
        .map(|st| {
            let name = format!("compute_{st}");
            if hlog(&name).exists() {
                log_of(&name)
            } else {
                Ok(latency::histogram())
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Part {
        load,
        kind: RowKind::Chain,
        histogram_us: whole("turnaround")?,
        max_us,
        misses: summary.deadline.misses,
        frames: summary.frames,
        wake_late_us: whole("wake_late_plant")?,
        woke_late_misses: 0,
        attributed: causes == summary.deadline.misses,
        ended_early,
        run: Some(out),
        compute,
    })
}

/// One slice of a load's rows: its load, how long, and the name of its files.
struct Slice {
    load: &'static str,
    seconds: f64,
    /// `none`, or `none-3` when a row has several slices.
    tag: String,
}

/// `hil bench realtime`.
pub fn realtime(a: &RealtimeBenchArgs) -> Result<ExitCode, CliError> {
    if !(a.seconds >= 0.5 && a.seconds <= 86_400.0) {
        return Err(CliError::usage(format!(
            "--seconds {}: allowed range [0.5, 86400]",
            a.seconds
        )));
    }
    if a.slices == 0 || a.seconds / f64::from(a.slices) < 0.5 {
        return Err(CliError::usage(format!(
            "--slices {}: allowed range [1, --seconds / 0.5 = {}] (a slice is at least 0.5 s)",
            a.slices,
            (a.seconds / 0.5).floor()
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
    let mut spun = Vec::new();
    for &l in &a.load {
        let load = Load::start(l, &dir)?;
        let mut parts: [Vec<Part>; 3] = Default::default();
        for i in 0..a.slices {
            let slice = Slice {
                load: l.name(),
                seconds: a.seconds / f64::from(a.slices),
                tag: if a.slices > 1 {
                    format!("{}-{}", l.name(), i + 1)
                } else {
                    l.name().into()
                },
            };
            for (k, kind) in RowKind::ALL.into_iter().enumerate() {
                // The chain's run keeps its cores polling itself (the launcher); the other
                // rows get the same terms here.
                let polling = (kind != RowKind::Chain).then(|| keep_polling(&s, &mut spun));
                parts[k].push(match kind {
                    RowKind::Cyclictest => cyclictest(
                        l.name(),
                        &s.pipeline.realtime,
                        period_us,
                        slice.seconds,
                        budget_us,
                    )?,
                    RowKind::Ring => ring(a, &s, &slice, &dir)?,
                    RowKind::Chain => chain(a, &slice, &dir)?,
                });
                drop(polling);
            }
        }
        for r in parts.into_iter().filter_map(merge) {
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
        if let (Some(ring), Some(ch)) = (of(RowKind::Ring), of(RowKind::Chain))
            && let Some((median, lo, hi)) = per_turn(&ch.slice_p99_us, &ring.slice_p99_us)
        {
            runtime::say!(
                "{}: chain / ring p99 per turn: median {median:.2} ({lo:.2}-{hi:.2}, {} turns)",
                l.name(),
                ch.slice_p99_us.len()
            );
        }
        if let Some(ch) = of(RowKind::Chain).filter(|ch| !ch.compute_p99_us.is_empty()) {
            let steps: Vec<String> = STAGES
                .iter()
                .filter_map(|st| {
                    let (p50, p99) = (ch.compute_p50_us.get(*st)?, ch.compute_p99_us.get(*st)?);
                    Some(format!("{st} {p50:.1} / {p99:.1}"))
                })
                .collect();
            runtime::say!(
                "{}: the chain's own work, each stage's step p50 / p99 [us]: {} (the controller's on its frames; the plant's step follows the turnaround, the others are in it)",
                l.name(),
                steps.join(", ")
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
        idle_spinners: spun,
        wait: s.pipeline.wait_strategy(),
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
        let h = [[5, 990], [50, 9], [700, 1]];
        assert_eq!(percentiles(&h), (5.0, 5.0, 50.0, 1000));
        let h = [[5, 990], [50, 5], [700, 5]];
        assert_eq!(
            percentiles(&h).2,
            700.0,
            "overflowed samples sit at the max"
        );
        assert_eq!(percentiles(&[]).3, 0);
    }

    fn part(kind: RowKind, hist: Vec<[u64; 2]>, misses: u64, run: &str, ended: &str) -> Part {
        Part {
            load: "cpu",
            kind,
            max_us: hist.last().map_or(0.0, |b| b[0] as f64 + 0.5),
            misses,
            frames: hist.iter().map(|b| b[1]).sum(),
            wake_late_us: hist.clone(),
            histogram_us: hist,
            woke_late_misses: misses,
            attributed: misses < 3,
            ended_early: (!ended.is_empty()).then(|| ended.into()),
            run: Some(run.into()),
            compute: Vec::new(),
        }
    }

    /// Step times [ns] for every stage: `n` of `ns` each.
    fn steps(n: u64, ns: u64) -> Vec<latency::Histogram<u64>> {
        STAGES
            .iter()
            .map(|_| {
                let mut h = latency::histogram();
                h.record_n(ns, n).unwrap();
                h
            })
            .collect()
    }

    /// The stages' step times of a chain row are its slices' together.
    #[test]
    fn a_chain_row_pools_its_slices_step_times() {
        let mut quiet = part(RowKind::Chain, vec![[40, 100]], 0, "a", "");
        quiet.compute = steps(99, 5_000);
        let mut busy = part(RowKind::Chain, vec![[40, 100]], 0, "b", "");
        busy.compute = steps(101, 20_000);
        let r = merge(vec![quiet, busy]).unwrap();
        for st in STAGES {
            assert!((r.compute_p50_us[st] - 20.0).abs() < 0.05, "{r:?}");
            assert!((r.compute_p99_us[st] - 20.0).abs() < 0.05, "{r:?}");
        }
        let ring = merge(vec![part(RowKind::Ring, vec![[40, 10]], 0, "c", "")]).unwrap();
        assert!(ring.compute_p99_us.is_empty());
    }

    /// A row of slices is their sum: a quiet slice and a busy one give the percentiles of
    /// both together, the larger maximum, the misses over all frames.
    #[test]
    fn slices_add_up_to_one_row() {
        let quiet = part(RowKind::Chain, vec![[40, 99], [60, 1]], 0, "a", "");
        let busy = part(RowKind::Chain, vec![[40, 50], [90, 50]], 2, "b", "");
        let r = merge(vec![quiet, busy]).unwrap();
        assert_eq!(r.histogram_us, vec![[40, 149], [60, 1], [90, 50]]);
        assert_eq!((r.p50_us, r.p99_us, r.samples), (40.0, 90.0, 200));
        assert_eq!(r.max_us, 90.5);
        assert_eq!(r.misses_per_10k, 100.0);
        assert_eq!(r.wake_late_p99_us, Some(90.0));
        assert_eq!(r.misses_attributed, Some(true));
        assert_eq!((r.slices, r.run.clone()), (2, Some("a".into())));
        assert_eq!(r.slice_runs, vec![PathBuf::from("a"), PathBuf::from("b")]);
        assert_eq!(r.slice_p99_us, vec![40.0, 90.0], "each slice's own p99");
        assert_eq!(r.status.as_deref(), Some("completed"));
        // An unexplained miss or an aborted slice in any slice shows in the row.
        let bad = part(RowKind::Chain, vec![[40, 10]], 5, "c", "aborted: x");
        let ok = part(RowKind::Chain, vec![[40, 10]], 0, "d", "");
        let r = merge(vec![ok, bad]).unwrap();
        assert_eq!(r.misses_attributed, Some(false));
        assert_eq!(r.status.as_deref(), Some("slice 2: aborted: x"));
        // One slice keeps its own files' names and lists no slices.
        let one = merge(vec![part(RowKind::Ring, vec![[30, 4]], 1, "e", "")]).unwrap();
        assert!(one.slice_runs.is_empty() && one.slices == 1 && one.slice_p99_us.is_empty());
        assert_eq!(one.status.as_deref(), Some("1 of 1 misses woke late"));
        assert!(merge(Vec::new()).is_none());
    }

    /// The per-turn ratio of two rows: the median of the turns' own ratios, and their range.
    #[test]
    fn per_turn_ratios_are_the_median_of_each_turns_own() {
        assert_eq!(
            per_turn(&[110.0, 60.0, 100.0], &[100.0, 50.0, 50.0]),
            Some((1.2, 1.1, 2.0))
        );
        assert_eq!(
            per_turn(&[90.0, 30.0], &[60.0, 30.0]),
            Some((1.25, 1.0, 1.5))
        );
        assert_eq!(per_turn(&[90.0], &[60.0]), None, "one slice: no turns");
        assert_eq!(
            per_turn(&[90.0, 1.0], &[60.0]),
            None,
            "rows of unequal turns"
        );
    }
}
