//! `hil doctor`: can this machine hold the base rate? Facts about the kernel, the cores,
//! the rights the real-time settings need, shared memory and the tools, each with a
//! verdict and what to do; and a timer test with the plant's own loop and settings.
//! [`MachineFacts`] is the part every `summary.json` carries.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// ok / warn / fail.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Fine for real time.
    Ok,
    /// Works, with a cost (misses to expect, a right missing).
    Warn,
    /// Real-time runs will not work as configured.
    Fail,
}

/// One line of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// What was checked (`kernel.preemption`).
    pub name: String,
    /// What was found.
    pub value: String,
    /// The verdict.
    pub verdict: Verdict,
    /// What to do about it (empty when nothing).
    pub advice: String,
}

pub use rundir::run::MachineFacts;

fn read(p: &str) -> String {
    std::fs::read_to_string(p)
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

fn uname() -> (String, String, String) {
    // SAFETY: uname fills a zeroed struct of the right type.
    unsafe {
        let mut u: libc::utsname = std::mem::zeroed();
        if libc::uname(&mut u) != 0 {
            return Default::default();
        }
        let s = |f: &[libc::c_char]| {
            std::ffi::CStr::from_ptr(f.as_ptr())
                .to_string_lossy()
                .into_owned()
        };
        (s(&u.nodename), s(&u.release), s(&u.version))
    }
}

fn preemption(version: &str) -> String {
    if read("/sys/kernel/realtime") == "1" || version.contains("PREEMPT_RT") {
        return "PREEMPT_RT".into();
    }
    // A dynamic kernel says which model is in force here (when debugfs is mounted).
    let dynamic = read("/sys/kernel/debug/sched/preempt");
    if let Some(m) = dynamic
        .split_whitespace()
        .find(|w| w.starts_with('(') && w.ends_with(')'))
    {
        return format!("PREEMPT_DYNAMIC ({})", m.trim_matches(['(', ')']));
    }
    if version.contains("PREEMPT_DYNAMIC") {
        // Without debugfs, the boot's choice, when it made one.
        match runtime::sched::kernel_cmdline_arg("preempt") {
            m if m.is_empty() => "PREEMPT_DYNAMIC".into(),
            m => format!("PREEMPT_DYNAMIC (preempt={m})"),
        }
    } else if version.contains("PREEMPT") {
        "PREEMPT".into()
    } else {
        "none or voluntary".into()
    }
}

/// Try SCHED_FIFO on a short-lived thread (the caller's policy is left alone).
fn fifo_allowed() -> bool {
    std::thread::spawn(|| {
        let param = libc::sched_param { sched_priority: 1 };
        // SAFETY: plain syscall on this thread, valid parameters.
        unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 }
    })
    .join()
    .unwrap_or(false)
}

/// Try mlockall, then undo it. `MCL_ONFAULT` asks the kernel the same question (its
/// limit check is that of `MCL_CURRENT` alone) without faulting in every page of the
/// process first: `MCL_CURRENT` alone took 4.1 ms here, and 1.0 ms more to undo, against
/// 1.2 + 0.7 ms with the flag (`strace`), in every `hil sim` and `hil run`. A kernel
/// older than 4.4 refuses the flag (EINVAL) and is asked without it.
fn mlock_allowed() -> bool {
    // SAFETY: mlockall/munlockall take flags only.
    unsafe {
        let mut ok = libc::mlockall(libc::MCL_CURRENT | libc::MCL_ONFAULT) == 0;
        if !ok && std::io::Error::last_os_error().raw_os_error() == Some(libc::EINVAL) {
            ok = libc::mlockall(libc::MCL_CURRENT) == 0;
        }
        if ok {
            libc::munlockall();
        }
        ok
    }
}

/// Gather the machine's facts (a few ms; no timer test).
pub fn machine_facts() -> MachineFacts {
    let (host, kernel, version) = uname();
    let cpu_model = read("/proc/cpuinfo")
        .lines()
        .find_map(|l| {
            l.strip_prefix("model name")
                .map(|r| r.trim_start_matches([' ', '\t', ':']).to_string())
        })
        .unwrap_or_default();
    let governor = match read("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor") {
        g if g.is_empty() => "none".into(),
        g => g,
    };
    MachineFacts {
        host,
        preemption: preemption(&version),
        kernel,
        cpu_model,
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
        isolated_cores: read("/sys/devices/system/cpu/isolated"),
        nohz_full: runtime::sched::kernel_cmdline_arg("nohz_full"),
        governor,
        fifo_allowed: fifo_allowed(),
        mlock_allowed: mlock_allowed(),
        rt_runtime_us: read("/proc/sys/kernel/sched_rt_runtime_us")
            .parse()
            .unwrap_or(950_000),
        cpuidle_driver: runtime::sched::cpuidle_driver(),
        // Opening for writing is the right the hold needs; nothing is requested until a
        // value is written, and closing withdraws it.
        cpu_dma_latency_allowed: std::fs::OpenOptions::new()
            .write(true)
            .open(runtime::sched::DMA_LATENCY)
            .is_ok(),
        idle: runtime::sched::kernel_cmdline_arg("idle"),
    }
}

/// What the timer test measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimerResult {
    /// Rate [Hz].
    pub rate_hz: f64,
    /// Length [s].
    pub seconds: f64,
    /// Wake-ups measured.
    pub wakeups: u64,
    /// Wake-up lateness percentiles [us].
    pub min_us: f64,
    /// Mean lateness [us] (cyclictest's "Avg").
    pub mean_us: f64,
    /// Median [us].
    pub p50_us: f64,
    /// 99th percentile [us].
    pub p99_us: f64,
    /// 99.9th percentile [us].
    pub p999_us: f64,
    /// Largest [us].
    pub max_us: f64,
    /// The plant's wake-up budget [us]: later than this, a miss is the plant's own
    /// (`plant_woke_late`).
    pub budget_us: f64,
    /// Wake-ups later than the budget.
    pub over_budget: u64,
    /// The core, priority and spin the loop ran with.
    pub core: Option<usize>,
    /// SCHED_FIFO priority (none: the default policy).
    pub fifo_priority: Option<u8>,
    /// The plant's `spin_us` [us].
    pub spin_us: f64,
    /// What the real-time set-up could not apply.
    pub warnings: Vec<String>,
}

/// Run the plant's frame clock (absolute deadlines, its sleep and spin) at `rate_hz` for
/// `seconds` on a thread with the plant's real-time settings; record every wake-up's
/// lateness. Allocation-free inside the loop.
pub fn timer_test(s: &scenario::Scenario, seconds: f64, rate_hz: f64) -> TimerResult {
    let rt = s.pipeline.realtime.clone();
    let settings = runtime::sched::Settings::realtime(&rt, scenario::Process::Plant);
    let period_ns = (1e9 / rate_hz).round() as u64;
    let budget_ns = {
        let mut at_rate = s.clone();
        at_rate.rates.base_rate_hz = rate_hz;
        frame::Schedule::of(&at_rate).deadline_budget_ns / 2
    };
    let spin_ns = (rt.spin_us * 1e3).round() as u64;
    let n = (seconds * rate_hz).round().max(1.0) as u64;
    // The plant's core kept polling as a run's launcher keeps it.
    let (spinners, spin_warning) =
        runtime::sched::keep_cores_polling(rt.cpu_idle, rt.cores.plant.as_slice());
    let (hist, sum, over, mut warnings) = std::thread::spawn(move || {
        let warnings = runtime::sched::apply(&settings);
        let mut h = latency::histogram();
        let (mut sum, mut over) = (0u128, 0u64);
        let t0 = ipc::clock::monotonic_ns() + 10_000_000;
        for k in 1..=n {
            let deadline = t0 + k * period_ns;
            runtime::sched::sleep_until(deadline, spin_ns);
            let late = ipc::clock::monotonic_ns().saturating_sub(deadline);
            h.saturating_record(late.max(1));
            sum += late as u128;
            over += u64::from(late > budget_ns);
            if runtime::signals::stop_requested() {
                break;
            }
        }
        (h, sum, over, warnings)
    })
    .join()
    .unwrap_or_else(|_| {
        (
            latency::histogram(),
            0,
            0,
            vec!["the timer thread panicked".into()],
        )
    });
    drop(spinners);
    warnings.extend(spin_warning);
    let us = |ns: u64| ns as f64 / 1e3;
    TimerResult {
        rate_hz,
        seconds,
        wakeups: hist.len(),
        min_us: us(hist.min()),
        mean_us: sum as f64 / hist.len().max(1) as f64 / 1e3,
        p50_us: us(hist.value_at_quantile(0.5)),
        p99_us: us(hist.value_at_quantile(0.99)),
        p999_us: us(hist.value_at_quantile(0.999)),
        max_us: us(hist.max()),
        budget_us: us(budget_ns),
        over_budget: over,
        core: settings.core,
        fifo_priority: settings.fifo_priority,
        spin_us: rt.spin_us,
        warnings,
    }
}

fn check(name: &str, value: impl Into<String>, verdict: Verdict, advice: &str) -> Check {
    Check {
        name: name.into(),
        value: value.into(),
        verdict,
        advice: advice.into(),
    }
}

/// The checks of a machine for scenario `s` (its plant core and priorities).
pub fn checks(f: &MachineFacts, s: &scenario::Scenario, ipc_base: &Path) -> Vec<Check> {
    use Verdict::*;
    let rt = &s.pipeline.realtime;
    let mut out = vec![check("kernel", &f.kernel, Ok, "")];
    let v = crate::version::Versions::of_build();
    out.push(if v.match_lock() {
        check("build", v.describe(), Ok, "")
    } else {
        check(
            "build",
            v.describe(),
            Warn,
            "this build links other versions than the tests ran with",
        )
    });
    out.push(if f.preemption == "PREEMPT_RT" {
        check("kernel.preemption", &f.preemption, Ok, "")
    } else {
        check(
            "kernel.preemption",
            &f.preemption,
            Warn,
            "not PREEMPT_RT: wake-ups can be milliseconds late under load; boot a PREEMPT_RT kernel (Debian: linux-image-rt-amd64) for a rig",
        )
    });
    out.push(check("cpu.model", &f.cpu_model, Ok, ""));
    out.push(if f.cpus >= 2 {
        check("cpu.count", f.cpus.to_string(), Ok, "")
    } else {
        check(
            "cpu.count",
            f.cpus.to_string(),
            Warn,
            "one CPU: the chain, the launcher and the recorder share it",
        )
    });
    let plant_core = rt.cores.plant;
    out.push(match (&f.isolated_cores[..], plant_core) {
        ("", _) => check(
            "cpu.isolated",
            "none",
            Warn,
            "no isolated cores: other work runs on the chain's cores; boot with isolcpus=1 nohz_full=1 (the plant's core)",
        ),
        (iso, Some(c)) if !cpu_list(iso).contains(&c) => check(
            "cpu.isolated",
            iso,
            Warn,
            &format!("the plant's core {c} is not isolated: set pipeline.realtime.cores.plant to an isolated one"),
        ),
        (iso, _) => check("cpu.isolated", iso, Ok, ""),
    });
    out.push(check(
        "cpu.nohz_full",
        if f.nohz_full.is_empty() { "none" } else { &f.nohz_full },
        if f.nohz_full.is_empty() { Warn } else { Ok },
        if f.nohz_full.is_empty() { "the scheduler tick interrupts the chain's cores (nohz_full= on the kernel command line)" } else { "" },
    ));
    out.push(match f.governor.as_str() {
        "performance" => check("cpu.governor", "performance", Ok, ""),
        "none" => check(
            "cpu.governor",
            "none (no cpufreq: the hypervisor or firmware decides)",
            Ok,
            "",
        ),
        g => check(
            "cpu.governor",
            g,
            Warn,
            "frequency changes add latency: cpupower frequency-set -g performance",
        ),
    });
    if let Some(c) = plant_core {
        let sib = read(&format!(
            "/sys/devices/system/cpu/cpu{c}/topology/thread_siblings_list"
        ));
        let others: Vec<usize> = cpu_list(&sib).into_iter().filter(|x| *x != c).collect();
        out.push(if others.is_empty() {
            check("cpu.smt", format!("core {c} has no SMT sibling"), Ok, "")
        } else {
            check(
                "cpu.smt",
                format!("core {c} shares its physical core with {others:?}"),
                Warn,
                "a sibling's load slows the plant: keep it idle (isolcpus both) or turn SMT off",
            )
        });
    }
    out.push(if f.fifo_allowed {
        check("rights.sched_fifo", "allowed", Ok, "")
    } else {
        check(
            "rights.sched_fifo",
            "refused",
            Fail,
            "real-time runs fall back to the default policy: run as root, give CAP_SYS_NICE, or set an rtprio limit in /etc/security/limits.conf",
        )
    });
    let memlock = {
        let mut r = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit writes into a valid struct.
        unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut r) };
        if r.rlim_cur == libc::RLIM_INFINITY {
            "unlimited".to_string()
        } else {
            format!("{} KiB", r.rlim_cur / 1024)
        }
    };
    out.push(if f.mlock_allowed || !rt.lock_memory {
        check("rights.mlockall", format!("{} (RLIMIT_MEMLOCK {memlock})", if f.mlock_allowed { "works" } else { "refused" }), Ok, "")
    } else {
        check(
            "rights.mlockall",
            format!("refused (RLIMIT_MEMLOCK {memlock})"),
            Warn,
            "pages of the chain can be swapped out: raise memlock (ulimit -l unlimited) or give CAP_IPC_LOCK",
        )
    });
    out.push(if f.rt_runtime_us < 0 {
        check("kernel.rt_throttling", "off (sched_rt_runtime_us = -1)", Ok, "")
    } else {
        check(
            "kernel.rt_throttling",
            format!("{} us of each second", f.rt_runtime_us),
            Ok,
            "FIFO tasks using more than this are stopped for the rest of the second; the chain uses far less unless spin_us is large",
        )
    });
    out.push(cpu_idle_check(rt.cpu_idle, f));
    // SAFETY: PR_GET_TIMERSLACK takes no pointer.
    let slack = unsafe { libc::prctl(libc::PR_GET_TIMERSLACK, 0, 0, 0, 0) };
    out.push(check(
        "timer_slack",
        format!("{slack} ns here; the chain sets {} ns", rt.timer_slack_ns),
        if rt.timer_slack_ns <= 1_000 { Ok } else { Warn },
        if rt.timer_slack_ns <= 1_000 {
            ""
        } else {
            "a large pipeline.realtime.timer_slack_ns makes wake-ups late on purpose"
        },
    ));
    out.push(shm_check());
    let stale = ipc::stale_runs(ipc_base);
    out.push(if stale.is_empty() {
        check(
            "shm.stale_runs",
            format!("none under {}", ipc_base.display()),
            Ok,
            "",
        )
    } else {
        check(
            "shm.stale_runs",
            format!(
                "{} run(s) whose launcher is gone under {}",
                stale.len(),
                ipc_base.display()
            ),
            Warn,
            "the next hil run removes them",
        )
    });
    out.push(tool_check(
        "tools.rerun",
        "rerun",
        &["--version"],
        "0.36.3",
        "the viewer: pip install rerun-sdk==0.36.3 (the recorder's version)",
    ));
    out.push(python_client_check());
    out
}

fn cpu_list(s: &str) -> Vec<usize> {
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        match part.split_once('-') {
            Some((a, b)) => {
                if let (Ok(a), Ok(b)) = (a.parse::<usize>(), b.parse::<usize>()) {
                    out.extend(a..=b);
                }
            }
            None => out.extend(part.parse::<usize>().ok()),
        }
    }
    out
}

/// Whether idle cores halt between frames, as the chain will run (`pipeline.realtime.cpu_idle`).
fn cpu_idle_check(cpu_idle: scenario::CpuIdle, f: &MachineFacts) -> Check {
    use Verdict::*;
    match (cpu_idle, f.cpu_dma_latency_allowed) {
        (scenario::CpuIdle::Os, _) => check(
            "cpu.idle",
            format!("cpu_idle = \"os\" (cpuidle driver {})", f.cpuidle_driver),
            Warn,
            "cores may halt between frames, and a halted vCPU comes back slow: the controller's step after one ran up to 6x slower here (pipeline.realtime.cpu_idle = \"poll\")",
        ),
        // The latency request is read by a cpuidle governor; with no cpuidle driver the
        // kernel's idle loop halts (HLT) whatever it asks, unless booted with idle=poll.
        // The launcher then keeps the chain's cores busy itself.
        (scenario::CpuIdle::Poll, _)
            if !runtime::sched::idle_request_acts(&f.cpuidle_driver, &f.idle) =>
        {
            check(
                "cpu.idle",
                "no cpuidle driver: the chain's cores are kept polling by idle-priority spinners",
                Ok,
                "a core's CPU time while a run lasts (the latency request has nothing to act on here); booting with idle=poll does it in the kernel",
            )
        }
        (scenario::CpuIdle::Poll, true) => check(
            "cpu.idle",
            format!(
                "the chain holds /dev/cpu_dma_latency at 0 us (cpuidle driver {})",
                f.cpuidle_driver
            ),
            Ok,
            "",
        ),
        (scenario::CpuIdle::Poll, false) => check(
            "cpu.idle",
            format!(
                "/dev/cpu_dma_latency refused (cpuidle driver {})",
                f.cpuidle_driver
            ),
            Warn,
            "cores may halt between frames: run as root to let the chain keep them polling",
        ),
    }
}

fn shm_check() -> Check {
    // SAFETY: statvfs writes into a zeroed struct; the path is a valid C string.
    let free = unsafe {
        let mut st: libc::statvfs = std::mem::zeroed();
        if libc::statvfs(c"/dev/shm".as_ptr(), &mut st) == 0 {
            Some(st.f_bavail as u64 * st.f_frsize as u64)
        } else {
            None
        }
    };
    let ours = std::fs::read_dir("/dev/shm")
        .map(|rd| {
            rd.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with("hil"))
                .count()
        })
        .unwrap_or(0);
    match free {
        Some(b) if b >= 64 << 20 => check(
            "shm.free",
            format!("{} MiB free, {ours} hil segment(s)", b >> 20),
            Verdict::Ok,
            "",
        ),
        Some(b) => check(
            "shm.free",
            format!("{} MiB free", b >> 20),
            Verdict::Warn,
            "a run needs a few MiB of /dev/shm per topic; free it or mount a larger tmpfs",
        ),
        None => check(
            "shm.free",
            "/dev/shm missing",
            Verdict::Fail,
            "iceoryx2 needs /dev/shm (a tmpfs)",
        ),
    }
}

fn tool_check(name: &str, bin: &str, args: &[&str], want: &str, advice: &str) -> Check {
    match std::process::Command::new(bin).args(args).output() {
        Ok(o) if o.status.success() => {
            let v = String::from_utf8_lossy(&o.stdout)
                .lines()
                .next()
                .unwrap_or("")
                .trim()
                .to_string();
            if v.contains(want) {
                check(name, v, Verdict::Ok, "")
            } else {
                check(
                    name,
                    v,
                    Verdict::Warn,
                    &format!("version differs from {want}: {advice}"),
                )
            }
        }
        _ => check(name, "not on PATH", Verdict::Warn, advice),
    }
}

fn python_client_check() -> Check {
    let py = std::env::var("HIL_PYTHON").unwrap_or_else(|_| "python3".into());
    let o = std::process::Command::new(&py)
        .args(["-c", "import hil_client, iceoryx2; print(iceoryx2.__version__ if hasattr(iceoryx2, '__version__') else 'installed')"])
        .output();
    match o {
        Ok(o) if o.status.success() => check(
            "tools.python_client",
            format!(
                "hil_client with iceoryx2 {} ({py})",
                String::from_utf8_lossy(&o.stdout).trim()
            ),
            Verdict::Ok,
            "",
        ),
        _ => check(
            "tools.python_client",
            format!("not importable by {py}"),
            Verdict::Ok,
            "optional, for external controllers: pip install iceoryx2==0.10.0 ./python",
        ),
    }
}

/// The timer test's line: its figures and the misses to expect.
pub fn timer_check(t: &TimerResult) -> Check {
    let per_min = t.over_budget as f64 / t.seconds.max(1e-9) * 60.0;
    let value = format!(
        "{} wake-ups at {} Hz: lateness p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us; {} over the plant's {:.0} us budget",
        t.wakeups, t.rate_hz, t.p50_us, t.p99_us, t.p999_us, t.max_us, t.over_budget, t.budget_us
    );
    if t.over_budget == 0 {
        check("timer", value, Verdict::Ok, "")
    } else {
        check(
            "timer",
            value,
            Verdict::Warn,
            &format!(
                "expect about {per_min:.0} deadline misses a minute from the plant's own wake-ups (plant_woke_late); give the run a miss budget or fix the checks above"
            ),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With no cpuidle driver the latency request holds nothing: the doctor says that
    /// spinners keep the cores polling instead (no root needed for them), and warns only
    /// where the request would act and may not be made.
    #[test]
    fn without_a_cpuidle_driver_spinners_stand_in_for_the_latency_request() {
        let mut f = MachineFacts {
            cpuidle_driver: "haltpoll".into(),
            cpu_dma_latency_allowed: true,
            ..MachineFacts::default()
        };
        let check = |f: &MachineFacts| cpu_idle_check(scenario::CpuIdle::Poll, f);
        assert_eq!(check(&f).verdict, Verdict::Ok);
        assert!(
            check(&f).value.contains("cpu_dma_latency"),
            "{:?}",
            check(&f)
        );
        f.cpu_dma_latency_allowed = false;
        assert_eq!(check(&f).verdict, Verdict::Warn);
        f.cpuidle_driver = "none".into();
        assert_eq!(check(&f).verdict, Verdict::Ok);
        assert!(check(&f).value.contains("spinners"), "{:?}", check(&f));
        f.idle = "poll".into();
        f.cpu_dma_latency_allowed = true;
        assert!(
            check(&f).value.contains("cpu_dma_latency"),
            "{:?}",
            check(&f)
        );
    }
}
