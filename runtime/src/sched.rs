//! Real-time set-up of a process: CPU pinning, SCHED_FIFO, mlockall, timer slack, idle
//! states. Each step that the user lacks the right for becomes a one-line warning, not a
//! failure.

use std::io::Write;
use std::sync::OnceLock;

/// What to apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Settings {
    /// Core to pin to.
    pub core: Option<usize>,
    /// SCHED_FIFO priority.
    pub fifo_priority: Option<u8>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE).
    pub lock_memory: bool,
    /// prctl(PR_SET_TIMERSLACK).
    pub timer_slack_ns: u64,
    /// Keep every core out of idle states while this process lives ([`hold_cores_awake`]).
    pub poll_idle: bool,
}

impl Settings {
    /// A scenario's real-time settings for `process`.
    pub fn realtime(rt: &scenario::RealtimeSettings, process: scenario::Process) -> Self {
        Self {
            core: rt.cores.get(process),
            fifo_priority: rt.fifo_priority.get(process),
            lock_memory: rt.lock_memory,
            timer_slack_ns: rt.timer_slack_ns,
            poll_idle: rt.cpu_idle == scenario::CpuIdle::Poll,
        }
    }
}

/// The open `/dev/cpu_dma_latency`: the kernel keeps the request while it is open, and
/// closes it when the process exits, however it exits.
static CPU_DMA_LATENCY: OnceLock<std::fs::File> = OnceLock::new();

/// Why the cores could not be kept out of idle states.
#[derive(Debug, thiserror::Error)]
pub enum HoldError {
    /// The device would not open for writing (it is root's, mode 0600).
    #[error("could not open {DMA_LATENCY} ({0}); cores may enter idle states (needs root)")]
    Open(std::io::Error),
    /// The request would not write.
    #[error("could not write 0 us to {DMA_LATENCY} ({0}); cores may enter idle states")]
    Write(std::io::Error),
}

/// The PM QoS device of the CPUs' idle exit latency.
pub const DMA_LATENCY: &str = "/dev/cpu_dma_latency";

/// Ask the kernel for an idle exit latency of 0 us on every core (PM QoS), held until the
/// process exits: the cores poll instead of halting, as under cyclictest, which does the
/// same unless told `--laptop`. On a KVM guest a halted vCPU comes back slow: a controller
/// step after 10 ms idle cost up to 6x its warm time here. The request is machine-wide;
/// several holders are one request.
pub fn hold_cores_awake() -> Result<(), HoldError> {
    if CPU_DMA_LATENCY.get().is_some() {
        return Ok(());
    }
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(DMA_LATENCY)
        .map_err(HoldError::Open)?;
    f.write_all(&0i32.to_ne_bytes()).map_err(HoldError::Write)?;
    let _ = CPU_DMA_LATENCY.set(f);
    Ok(())
}

/// Whether this process holds the 0 us idle-latency request of [`hold_cores_awake`].
pub fn holds_cores_awake() -> bool {
    CPU_DMA_LATENCY.get().is_some()
}

/// Whether the 0 us request of [`hold_cores_awake`] keeps idle cores polling on a machine
/// with this cpuidle driver (`/sys/devices/system/cpu/cpuidle/current_driver`, empty or
/// `none` when there is none) and kernel `idle=` argument: a cpuidle governor reads the
/// request; with no driver the kernel's idle loop halts whatever it asks, unless booted
/// `idle=poll`, which polls anyway.
pub fn idle_request_acts(cpuidle_driver: &str, kernel_idle: &str) -> bool {
    !matches!(cpuidle_driver.trim(), "" | "none") || kernel_idle.trim() == "poll"
}

/// The cpuidle driver of this machine (`/sys/devices/system/cpu/cpuidle/current_driver`),
/// `none` when there is none.
pub fn cpuidle_driver() -> String {
    match std::fs::read_to_string("/sys/devices/system/cpu/cpuidle/current_driver") {
        Ok(d) if !d.trim().is_empty() => d.trim().to_string(),
        _ => "none".into(),
    }
}

/// The value of `name=` on the kernel command line (empty: not given).
pub fn kernel_cmdline_arg(name: &str) -> String {
    let cmdline = std::fs::read_to_string("/proc/cmdline").unwrap_or_default();
    let key = format!("{name}=");
    cmdline
        .split_whitespace()
        .find_map(|w| w.strip_prefix(key.as_str()).map(String::from))
        .unwrap_or_default()
}

/// [`idle_request_acts`] on this machine.
pub fn idle_request_acts_here() -> bool {
    idle_request_acts(&cpuidle_driver(), &kernel_cmdline_arg("idle"))
}

/// Threads at `SCHED_IDLE` that keep cores busy, so that a core never halts between
/// frames: what `cpu_idle = "poll"` asks of the kernel, where the kernel cannot do it (no
/// cpuidle driver to read the request, [`idle_request_acts`]). Any other thread preempts
/// them at once, normal ones too; they touch no memory but their stop flag. On a
/// Firecracker guest without a cpuidle driver a halted vCPU comes back slow: a hop of the
/// chain cost 20 us at p50 against 11 us with a spinner on its core, the plant's step 2.9
/// against 1.4 (README, "Real-time"). Told to stop when dropped.
#[derive(Debug)]
pub struct IdleSpinners {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    cores: Vec<usize>,
    tids: Vec<libc::pid_t>,
}

/// Why the spinners could not all start.
#[derive(Debug, thiserror::Error)]
pub enum SpinnerError {
    /// The thread would not spawn.
    #[error("could not start the idle spinner of core {core}: {source}")]
    Spawn {
        /// The core.
        core: usize,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The thread could not pin itself or leave the normal scheduling class.
    #[error("the idle spinner of core {core} stopped: {reason}")]
    Setup {
        /// The core.
        core: usize,
        /// What failed.
        reason: String,
    },
}

impl IdleSpinners {
    /// One spinner per distinct core of `cores`, each pinned there at `SCHED_IDLE`; returns
    /// when every one runs in its class (or has failed, and is stopped).
    pub fn start(cores: &[usize]) -> Result<Self, SpinnerError> {
        use std::sync::atomic::{AtomicBool, Ordering};
        let mut wanted = cores.to_vec();
        wanted.sort_unstable();
        wanted.dedup();
        let mut me = Self {
            stop: std::sync::Arc::new(AtomicBool::new(false)),
            cores: Vec::new(),
            tids: Vec::new(),
        };
        for core in wanted {
            let stop = me.stop.clone();
            let (ready, started) = std::sync::mpsc::sync_channel(1);
            // Detached: the drop tells it to stop and does not wait for it.
            std::thread::Builder::new()
                .name(format!("idle-spin-{core}"))
                .spawn(move || {
                    let setup = if !pin(core) {
                        Err(format!("core {core} is not available"))
                    } else {
                        let param = libc::sched_param { sched_priority: 0 };
                        // SAFETY: a plain syscall on the calling thread with a valid argument.
                        if unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) } != 0 {
                            Err(format!("SCHED_IDLE refused: {}", errno()))
                        } else {
                            // SAFETY: gettid has no preconditions.
                            Ok(unsafe { libc::gettid() })
                        }
                    };
                    let ok = setup.is_ok();
                    let _ = ready.send(setup);
                    while ok && !stop.load(Ordering::Relaxed) {
                        std::hint::spin_loop();
                    }
                })
                .map_err(|source| SpinnerError::Spawn { core, source })?;
            match started.recv() {
                Ok(Ok(tid)) => {
                    me.cores.push(core);
                    me.tids.push(tid);
                }
                Ok(Err(reason)) => return Err(SpinnerError::Setup { core, reason }),
                Err(_) => {
                    return Err(SpinnerError::Setup {
                        core,
                        reason: "the thread ended before it started".into(),
                    });
                }
            }
        }
        Ok(me)
    }

    /// The cores spun on, ascending.
    pub fn cores(&self) -> &[usize] {
        &self.cores
    }

    /// The spinner threads' ids (`gettid`), one per core of [`IdleSpinners::cores`].
    pub fn thread_ids(&self) -> &[libc::pid_t] {
        &self.tids
    }
}

impl Drop for IdleSpinners {
    /// Tell the spinners to stop and let them go without waiting: on a loaded core an
    /// idle-class thread may not run for a second (a launcher that joined them took 1.4 s
    /// to exit after a crashed peer under two busy loops). Each is moved back to the
    /// normal class first, where permitted, so that it ends within a time slice.
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let param = libc::sched_param { sched_priority: 0 };
        for &tid in &self.tids {
            // SAFETY: a plain syscall on a thread of this process; a thread that has ended
            // meanwhile makes it fail with ESRCH, which is ignored.
            unsafe { libc::sched_setscheduler(tid, libc::SCHED_OTHER, &param) };
        }
    }
}

/// What `cpu_idle` asks for `cores` from the process that supervises them (the launcher,
/// the real-time bench, `hil doctor`'s timer test): with `"poll"` on a machine whose kernel
/// cannot act on the latency request ([`idle_request_acts_here`]), spinners on `cores`;
/// otherwise none (the processes' own request suffices, or `"os"` wants none). A spinner
/// that cannot start is a warning, not a failure.
pub fn keep_cores_polling(
    cpu_idle: scenario::CpuIdle,
    cores: &[usize],
) -> (Option<IdleSpinners>, Option<String>) {
    if cpu_idle != scenario::CpuIdle::Poll || cores.is_empty() || idle_request_acts_here() {
        return (None, None);
    }
    match IdleSpinners::start(cores) {
        Ok(s) => (Some(s), None),
        Err(e) => (None, Some(format!("{e}; idle cores halt between frames"))),
    }
}

fn errno() -> String {
    std::io::Error::last_os_error().to_string()
}

/// Apply the settings to the calling thread (and what it spawns later); returns warnings.
pub fn apply(s: &Settings) -> Vec<String> {
    let mut warnings = Vec::new();
    if s.poll_idle
        && let Err(e) = hold_cores_awake()
    {
        warnings.push(e.to_string());
    }
    if let Some(core) = s.core {
        let available = core_affinity::get_core_ids().unwrap_or_default();
        match available.iter().find(|c| c.id == core) {
            Some(id) if core_affinity::set_for_current(*id) => {}
            Some(_) => warnings.push(format!("could not pin to core {core}; running unpinned")),
            None => warnings.push(format!(
                "core {core} is not available (allowed: {:?}); running unpinned",
                available.iter().map(|c| c.id).collect::<Vec<_>>()
            )),
        }
    }
    // SAFETY: plain syscalls on the calling thread with valid arguments.
    unsafe {
        if libc::prctl(libc::PR_SET_TIMERSLACK, s.timer_slack_ns as libc::c_ulong) != 0 {
            warnings.push(format!(
                "could not set the timer slack to {} ns: {}",
                s.timer_slack_ns,
                errno()
            ));
        }
        if s.lock_memory && libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) != 0 {
            warnings.push(format!(
                "mlockall failed ({}); memory may page (needs CAP_IPC_LOCK or a memlock limit)",
                errno()
            ));
        }
        if let Some(p) = s.fifo_priority {
            let param = libc::sched_param {
                sched_priority: p as libc::c_int,
            };
            if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) != 0 {
                warnings.push(format!(
                    "SCHED_FIFO priority {p} refused ({}); running at the default policy (needs CAP_SYS_NICE or an rtprio limit)",
                    errno()
                ));
            }
        }
    }
    warnings
}

/// The first core this thread may run on that is not in `taken`.
pub fn free_core(taken: &[usize]) -> Option<usize> {
    core_affinity::get_core_ids()
        .unwrap_or_default()
        .into_iter()
        .map(|c| c.id)
        .find(|c| !taken.contains(c))
}

/// Pin the calling thread to `core`; false if it is not available.
pub fn pin(core: usize) -> bool {
    core_affinity::get_core_ids()
        .unwrap_or_default()
        .into_iter()
        .find(|c| c.id == core)
        .is_some_and(core_affinity::set_for_current)
}

/// The cores the calling thread may run on now.
pub fn allowed_cores() -> Vec<usize> {
    core_affinity::get_core_ids()
        .unwrap_or_default()
        .iter()
        .map(|c| c.id)
        .collect()
}

/// Let the calling thread run on `cores` (any the cpuset allows, also outside its current
/// mask, unlike [`pin`]); false if the kernel refused.
pub fn set_affinity(cores: &[usize]) -> bool {
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET and sched_setaffinity get a
    // valid set of the size passed.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for c in cores {
            libc::CPU_SET(*c, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
    }
}

/// Sleep to `deadline_ns` on the absolute clock; with `spin_ns` > 0, sleep to
/// `deadline_ns - spin_ns` and spin the rest (trades CPU for a punctual wake-up). The
/// plant's frame clock, and `hil doctor`'s timer test, so the test measures the loop a run
/// uses.
pub fn sleep_until(deadline_ns: u64, spin_ns: u64) {
    if spin_ns == 0 {
        while ipc::clock::monotonic_ns() < deadline_ns {
            ipc::clock::sleep_until_ns(deadline_ns);
            if crate::signals::stop_requested() {
                return;
            }
        }
        return;
    }
    ipc::clock::sleep_until_ns(deadline_ns.saturating_sub(spin_ns));
    while ipc::clock::monotonic_ns() < deadline_ns {
        std::hint::spin_loop();
    }
}

/// A core this run holds on this machine for its lockstep chain, until dropped.
///
/// The claim is an abstract Unix socket named `hil-core-<N>`: binding it succeeds for one
/// process only, leaves no file behind, and the kernel releases it when the holder exits,
/// however it exits. Runs in other network namespaces (containers) do not see it.
#[derive(Debug)]
pub struct CoreClaim {
    core: usize,
    _socket: std::os::unix::net::UnixListener,
}

impl CoreClaim {
    /// The first core of `cores` that no other run holds; `None` when all are held.
    pub fn take(cores: &[usize]) -> Option<Self> {
        cores.iter().find_map(|&core| Self::hold(core))
    }

    /// `core`, unless another run holds it.
    pub fn hold(core: usize) -> Option<Self> {
        use std::os::linux::net::SocketAddrExt;
        let name = format!("hil-core-{core}");
        let addr = std::os::unix::net::SocketAddr::from_abstract_name(name.as_bytes()).ok()?;
        let socket = std::os::unix::net::UnixListener::bind_addr(&addr).ok()?;
        Some(Self {
            core,
            _socket: socket,
        })
    }

    /// The core held.
    pub fn core(&self) -> usize {
        self.core
    }
}

/// Lockstep's placement of a chain stage: pinned to the run's `core`, at `SCHED_BATCH`.
///
/// The chain is serial (each stage waits for the one before it), so on one core it loses
/// no parallelism and saves the cross-core wake-ups. `SCHED_BATCH` turns off wake-up
/// preemption: a woken stage waits for its waker to go to sleep instead of preempting it
/// and switching back, so a hop costs one context switch instead of two. Needs no
/// privilege; a refusal becomes a warning.
pub fn share_core(core: usize) -> Vec<String> {
    let mut warnings = Vec::new();
    // Not `pin`: the launcher hands its children a mask without the chain's core.
    if !set_affinity(&[core]) {
        warnings.push(format!(
            "could not pin to core {core} ({}); running on cores {:?}",
            errno(),
            allowed_cores()
        ));
    }
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: a plain syscall on the calling thread with a valid parameter.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_BATCH, &param) } != 0 {
        warnings.push(format!(
            "SCHED_BATCH refused ({}); running at the default policy",
            errno()
        ));
    }
    warnings
}

pub use rundir::process::Placement;

/// The calling thread's placement now.
pub fn placement_of_self() -> Placement {
    {
        // SAFETY: a plain syscall on the calling thread.
        let policy = match unsafe { libc::sched_getscheduler(0) } {
            libc::SCHED_OTHER => "other",
            libc::SCHED_BATCH => "batch",
            libc::SCHED_IDLE => "idle",
            libc::SCHED_FIFO => "fifo",
            libc::SCHED_RR => "rr",
            _ => "unknown",
        };
        Placement {
            cores: allowed_cores(),
            policy: policy.into(),
            cpu_dma_latency_us: holds_cores_awake().then_some(0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two claims never hold the same core; a dropped claim frees its core.
    #[test]
    fn a_core_is_held_by_one_claim_at_a_time() {
        // High core numbers no machine running the tests has, so that the claims of runs
        // the suite starts meanwhile are not disturbed.
        let cores = [4000, 4001];
        let a = CoreClaim::take(&cores).expect("a free core");
        let b = CoreClaim::take(&cores).expect("the other core");
        assert_ne!(a.core(), b.core());
        assert!(CoreClaim::take(&cores).is_none(), "both cores are held");
        let freed = a.core();
        drop(a);
        let c = CoreClaim::take(&cores).expect("the freed core");
        assert_eq!(c.core(), freed);
    }

    /// The latency request keeps cores polling only where something reads it.
    #[test]
    fn the_latency_request_acts_with_a_cpuidle_driver_or_idle_poll() {
        assert!(idle_request_acts("haltpoll\n", ""));
        assert!(idle_request_acts("intel_idle", ""));
        assert!(!idle_request_acts("none\n", ""));
        assert!(!idle_request_acts("", "halt"));
        assert!(idle_request_acts("none", "poll"));
    }

    /// A spinner runs on its core in the idle class (so it never competes with a stage)
    /// and is gone once the guard drops.
    #[test]
    fn spinners_run_at_idle_priority_on_their_core_and_stop_when_dropped() {
        let core = allowed_cores()[0];
        let s = IdleSpinners::start(&[core, core]).expect("a spinner");
        assert_eq!(s.cores(), [core], "one spinner per distinct core");
        let tid = s.thread_ids()[0];
        // SAFETY: plain syscalls on a thread of this process that lives while `s` does.
        let (policy, on) = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            let got =
                libc::sched_getaffinity(tid, std::mem::size_of::<libc::cpu_set_t>(), &mut set);
            assert_eq!(got, 0, "{}", errno());
            let on: Vec<usize> = (0..libc::CPU_SETSIZE as usize)
                .filter(|c| libc::CPU_ISSET(*c, &set))
                .collect();
            (libc::sched_getscheduler(tid), on)
        };
        assert_eq!(policy, libc::SCHED_IDLE);
        assert_eq!(on, [core]);
        let task = format!("/proc/self/task/{tid}");
        assert!(std::path::Path::new(&task).exists());
        drop(s);
        // Not joined (see the drop): it ends once it runs, which on a loaded machine
        // (scripts/test-under-load.sh) may take a while.
        let gone = (0..10_000).any(|_| {
            std::thread::sleep(std::time::Duration::from_millis(1));
            !std::path::Path::new(&task).exists()
        });
        assert!(gone, "{task} still there 10 s after the drop");
    }

    /// A core that does not exist is an error naming it, and nothing keeps spinning.
    #[test]
    fn a_spinner_on_a_missing_core_is_an_error() {
        let e = IdleSpinners::start(&[4000]).expect_err("no core 4000");
        assert!(e.to_string().contains("core 4000"), "{e}");
    }
}
