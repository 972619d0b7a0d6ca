//! The `[pipeline]` section: how `hil run` runs the process set, and the vocabulary of the
//! set (its processes, their modes and waits).

use serde::{Deserialize, Serialize};

/// How the process set runs the frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Nobody sleeps; each stage waits for its input: deterministic, as fast as possible.
    #[default]
    Lockstep,
    /// The plant starts frame k at t0 + k dt and waits for the surfaces until a deadline.
    Realtime,
}

/// How a process of the chain waits for its input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum WaitStrategy {
    /// `"futex"` with the built-in controller (lockstep and real time), `"event"` with an
    /// external or a remote controller: [`Pipeline::wait_strategy`].
    #[default]
    Auto,
    /// Sleep on an iceoryx2 event until the publisher notifies (no CPU while waiting).
    Event,
    /// Poll the queue, yielding the CPU between polls (lockstep only: a measurement and
    /// throughput option that trades CPU for hop latency).
    Poll,
    /// Spin on the queue for up to `pipeline.spin_wait_us`, then sleep on the event
    /// (lockstep only). Adaptive: a stage whose last wait outlasted the spin sleeps at once
    /// (probing again every 16th wait), so only the short waits spin. Pays only when the
    /// stages have cores of their own.
    Spin,
    /// Sleep on a futex in the run's shared memory (hil's own processes only): a
    /// notify costs no system call unless the subscriber sleeps, a wake-up two instead of
    /// an iceoryx2 event's three socket calls. External and remote controllers sleep on
    /// iceoryx2 events, so they need `"event"`.
    Futex,
}

/// One value per process of the frame chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PerProcess<T> {
    /// plant-proc.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<T>,
    /// sensor-proc.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<T>,
    /// controller-proc.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<T>,
    /// actuator-proc.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuator: Option<T>,
    /// link-proc (runs with the controller on another host).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<T>,
}

impl<T: Copy> PerProcess<T> {
    /// The value for a process (none for the recorder, which is not in the chain).
    pub fn get(&self, process: Process) -> Option<T> {
        match process {
            Process::Plant => self.plant,
            Process::Sensor => self.sensor,
            Process::Controller => self.controller,
            Process::Actuator => self.actuator,
            Process::Link => self.link,
            Process::Recorder => None,
        }
    }
}

/// A process of a run: the four of the frame chain, in chain order, and the recorder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Process {
    /// The F-16 plant, the timing master.
    Plant,
    /// The sensor model.
    Sensor,
    /// The controller.
    Controller,
    /// The actuators.
    Actuator,
    /// The rerun recorder (not real time, not in the chain).
    Recorder,
    /// The bridge to the controller on another host (in the controller's place on the
    /// plant host; beside the controller on its host).
    Link,
}

impl Process {
    /// The frame chain, in chain order.
    pub const CHAIN: [Process; 4] = [
        Process::Plant,
        Process::Sensor,
        Process::Controller,
        Process::Actuator,
    ];

    /// Short name, as in configuration keys and reports: `plant`, ..., `recorder`.
    pub fn name(self) -> &'static str {
        match self {
            Process::Plant => "plant",
            Process::Sensor => "sensor",
            Process::Controller => "controller",
            Process::Actuator => "actuator",
            Process::Recorder => "recorder",
            Process::Link => "link",
        }
    }

    /// Its executable: `plant-proc`, ..., `recorder`.
    pub fn binary(self) -> &'static str {
        match self {
            Process::Plant => "plant-proc",
            Process::Sensor => "sensor-proc",
            Process::Controller => "controller-proc",
            Process::Actuator => "actuator-proc",
            Process::Recorder => "recorder",
            Process::Link => "link-proc",
        }
    }

    /// Position in the chain (0 plant .. 3 actuator; 4 the recorder, 5 the link), the
    /// process number of its stats samples.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The process of chain position `i`.
    pub fn from_index(i: usize) -> Option<Process> {
        Self::CHAIN.get(i).copied()
    }
}

impl std::fmt::Display for Process {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Scheduling of the lockstep mode.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LockstepSettings {
    /// The four stages of the chain share one core, which the launcher holds for the run
    /// so that no other lockstep run on the machine takes it, at `SCHED_BATCH` (no
    /// wake-up preemption). `false`: unpinned, at the default policy. Ignored with
    /// `wait = "spin"`, which needs cores of their own.
    #[serde(default = "yes")]
    pub share_core: bool,
}

impl Default for LockstepSettings {
    fn default() -> Self {
        Self { share_core: true }
    }
}

/// What the cores do when a real-time process has nothing to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CpuIdle {
    /// Every real-time process holds a PM QoS request of 0 us on `/dev/cpu_dma_latency`
    /// while it runs, as cyclictest does by default: no core enters an idle state, an idle
    /// core polls. On a KVM guest a halted vCPU comes back slow: a controller step after
    /// 10 ms idle cost 1.35-6.35x its back-to-back time, mostly 1.03-1.35x with the request
    /// held (`cargo bench -p controller-proc`). Needs root (the device is 0600). Where no
    /// cpuidle driver reads the request (and the kernel was not booted `idle=poll`), the
    /// launcher keeps the chain's cores busy with `SCHED_IDLE` spinners instead, which any
    /// thread preempts: a core's CPU time while the run lasts.
    #[default]
    Poll,
    /// The kernel's idle governor decides (saves power; a laptop's battery).
    Os,
}

/// Scheduling of the real-time mode (lockstep is [`LockstepSettings`]: never FIFO, since
/// it keeps a core busy and FIFO tasks that saturate a core get throttled).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeSettings {
    /// CPU core per process; absent = not pinned.
    #[serde(default = "default_cores")]
    pub cores: PerProcess<usize>,
    /// SCHED_FIFO priority (1..99) per process; absent = default policy.
    #[serde(default = "default_priorities")]
    pub fifo_priority: PerProcess<u8>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE) in every process.
    #[serde(default = "yes")]
    pub lock_memory: bool,
    /// Timer slack of every process [ns] (Linux default 50 000; 1 makes sleeps precise).
    #[serde(default = "default_slack")]
    pub timer_slack_ns: u64,
    /// The plant sleeps until this long before its frame start, then spins [us]; 0 = sleep only.
    #[serde(default)]
    pub spin_us: f64,
    /// Idle states while the run lasts.
    #[serde(default)]
    pub cpu_idle: CpuIdle,
    /// On the frame before each controller frame, once that frame's command is out, the
    /// controller process repeats its law's last step on a spare copy, which then takes
    /// the law's place (`controller_proc::rehearsal`): the step that answers the next
    /// measurement finds its code and data warm. Same commands, bit for bit; one more
    /// step of CPU per controller step, off the critical path. No effect on a controller
    /// FMU or with the controller at the base rate.
    #[serde(default = "yes")]
    pub rehearse_controller: bool,
}

/// `true`, as a serde default.
pub(crate) fn yes() -> bool {
    true
}
fn default_slack() -> u64 {
    1
}
fn default_cores() -> PerProcess<usize> {
    PerProcess {
        plant: Some(0),
        sensor: Some(0),
        controller: Some(0),
        actuator: Some(0),
        // With the chain, below its priorities (so it never preempts a stage): measured on
        // a 2-vCPU VM, waking a thread on the idle other core costs more than sharing one
        // (link on core 1: link_rtt p99 3.8-5.2 ms; on core 0: 1.5-1.8 ms).
        link: Some(0),
    }
}
fn default_priorities() -> PerProcess<u8> {
    PerProcess {
        plant: Some(80),
        sensor: Some(77),
        controller: Some(78),
        actuator: Some(79),
        link: Some(70),
    }
}

impl RealtimeSettings {
    /// The cores the chain's stages are pinned to, in the chain's order (repeats kept).
    pub fn chain_cores(&self) -> Vec<usize> {
        Process::CHAIN
            .iter()
            .filter_map(|p| self.cores.get(*p))
            .collect()
    }
}

impl Default for RealtimeSettings {
    fn default() -> Self {
        Self {
            cores: default_cores(),
            fifo_priority: default_priorities(),
            lock_memory: true,
            timer_slack_ns: default_slack(),
            spin_us: 0.0,
            cpu_idle: CpuIdle::Poll,
            rehearse_controller: true,
        }
    }
}

/// How `hil run` runs the process set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pipeline {
    /// Lockstep or real-time.
    #[serde(default)]
    pub mode: Mode,
    /// How the chain's processes wait for input.
    #[serde(default)]
    pub wait: WaitStrategy,
    /// With `wait = "spin"`: the longest a stage spins before it sleeps [us], (0, 1000].
    #[serde(default = "default_spin_wait")]
    pub spin_wait_us: f64,
    /// Lockstep: a stage wakes the next one once per batch, just before it sleeps itself,
    /// instead of once per sample (`false` for the per-sample comparison in
    /// `hil bench pipeline`). Real time always wakes per sample.
    #[serde(default = "yes")]
    pub batch_wakeups: bool,
    /// Deadline misses allowed for a passing verdict.
    #[serde(default)]
    pub max_misses: u64,
    /// Real-time: consecutive misses after which the run aborts (a stage stopped answering).
    #[serde(default = "default_abort_misses")]
    pub abort_after_consecutive_misses: u64,
    /// Real time: simulated seconds per wall-clock second. 1 is real time; 0.2 runs each
    /// frame in five times its period (a slow controller flown in paced time), 2 twice as
    /// fast. The deadlines scale with the period (the plant's budget does not).
    #[serde(default = "default_speed")]
    pub speed: f64,
    /// Real-time: the plant's own integration budget [us]; the deadline for a frame's
    /// surfaces is the frame's end minus this.
    #[serde(default = "default_budget")]
    pub plant_budget_us: f64,
    /// Lockstep: no progress for this long aborts the run [s].
    #[serde(default = "default_watchdog")]
    pub watchdog_s: f64,
    /// Time allowed for every process to start and connect its ports [s].
    #[serde(default = "default_connect")]
    pub connect_timeout_s: f64,
    /// Lockstep scheduling.
    #[serde(default)]
    pub lockstep: LockstepSettings,
    /// Real-time scheduling.
    #[serde(default)]
    pub realtime: RealtimeSettings,
    /// Who fills the controller slot: the built-in law, or a process of the user's
    /// (`hil run --controller external`; `docs/wire.md`).
    #[serde(default)]
    pub controller: ControllerSlot,
    /// How long `hil run` waits for an external controller to attach [s], (0, 3600].
    #[serde(default = "default_attach")]
    pub attach_timeout_s: f64,
    /// The link to a controller on another host (`controller = "remote"`).
    #[serde(default)]
    pub link: LinkSettings,
}

/// The link to the controller host, over Zenoh (`hil run --controller remote`). The plant
/// host listens, the controller host connects.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkSettings {
    /// Where the plant host listens: `tcp/ADDR:PORT` (Zenoh's endpoint syntax).
    #[serde(default = "default_endpoint")]
    pub endpoint: String,
    /// Allow listening beyond loopback. Anyone who reaches the port can join the run, so
    /// this is an explicit choice (`--link-expose`); see the README on security.
    #[serde(default)]
    pub expose: bool,
    /// Zenoh's session lease [ms], [100, 60000]: how long a silent peer (a stopped
    /// process, a cut cable) counts as alive.
    #[serde(default = "default_lease")]
    pub lease_ms: u64,
    /// TLS for the link (Zenoh's own), absent = plain TCP.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tls: Option<TlsSettings>,
}

/// Zenoh TLS on the plant host's listener.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsSettings {
    /// The listener's certificate (PEM).
    pub certificate: std::path::PathBuf,
    /// Its private key (PEM).
    pub private_key: std::path::PathBuf,
    /// Require a client certificate signed by `root_ca` (mutual TLS).
    #[serde(default)]
    pub mutual: bool,
    /// CA that signs client certificates (mutual TLS only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub root_ca: Option<std::path::PathBuf>,
}

fn default_endpoint() -> String {
    "tcp/127.0.0.1:7447".into()
}
fn default_lease() -> u64 {
    1000
}

impl Default for LinkSettings {
    fn default() -> Self {
        Self {
            endpoint: default_endpoint(),
            expose: false,
            lease_ms: default_lease(),
            tls: None,
        }
    }
}

/// A parsed `tcp/HOST:PORT` endpoint.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkEndpoint {
    /// Host name or address (IPv6 without brackets).
    pub host: String,
    /// TCP port.
    pub port: u16,
}

/// Why a link endpoint does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EndpointError {
    /// Not of the form `tcp/HOST:PORT`.
    #[error("expected tcp/HOST:PORT, e.g. tcp/127.0.0.1:7447")]
    Form,
    /// The port is not a number in [1, 65535].
    #[error("port {port:?}: allowed range [1, 65535]")]
    Port {
        /// The port as written.
        port: String,
    },
}

impl LinkEndpoint {
    /// Parse `tcp/HOST:PORT` (`tcp/[::1]:7447` for IPv6); the error says what is allowed.
    pub fn parse(s: &str) -> Result<Self, EndpointError> {
        let rest = s.strip_prefix("tcp/").ok_or(EndpointError::Form)?;
        let (host, port) = rest.rsplit_once(':').ok_or(EndpointError::Form)?;
        let host = host.trim_start_matches('[').trim_end_matches(']');
        let port: u16 = port
            .parse()
            .ok()
            .filter(|p| *p > 0)
            .ok_or_else(|| EndpointError::Port { port: port.into() })?;
        if host.is_empty() || host.contains(|c: char| c.is_whitespace() || c == '/') {
            return Err(EndpointError::Form);
        }
        Ok(Self {
            host: host.into(),
            port,
        })
    }

    /// Whether the host is this machine only (127.0.0.0/8, ::1, localhost).
    pub fn is_loopback(&self) -> bool {
        self.host == "localhost"
            || self
                .host
                .parse::<std::net::IpAddr>()
                .is_ok_and(|a| a.is_loopback())
    }

    /// Zenoh's endpoint string, `tcp/...` or with TLS `tls/...`.
    pub fn zenoh(&self, tls: bool) -> String {
        let host = if self.host.contains(':') {
            format!("[{}]", self.host)
        } else {
            self.host.clone()
        };
        format!("{}/{host}:{}", if tls { "tls" } else { "tcp" }, self.port)
    }
}

/// Who fills the controller slot of the chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ControllerSlot {
    /// The built-in Shin & Kim law (`controller-proc`).
    #[default]
    Builtin,
    /// A process the user starts, attaching to the run over iceoryx2: it answers controller
    /// frames only, and the actuator holds the command in force between them.
    External,
    /// A controller on another host, over the link (`hil run --controller remote` here,
    /// `hil controller` there): like an external one, it answers controller frames only.
    Remote,
}

fn default_attach() -> f64 {
    60.0
}

fn default_abort_misses() -> u64 {
    200
}
fn default_speed() -> f64 {
    1.0
}
fn default_budget() -> f64 {
    100.0
}
fn default_spin_wait() -> f64 {
    50.0
}
fn default_watchdog() -> f64 {
    5.0
}
fn default_connect() -> f64 {
    10.0
}

impl Pipeline {
    /// The wait the processes use: `wait`, with `"auto"` resolved: futex wake-ups where
    /// every sleeper is one of hil's processes (the built-in controller), in both modes;
    /// events where an outside controller sleeps on them. In real time the futex halved
    /// the chain's hops against events (README, "Real-time").
    pub fn wait_strategy(&self) -> WaitStrategy {
        match self.wait {
            WaitStrategy::Auto if self.controller == ControllerSlot::Builtin => WaitStrategy::Futex,
            WaitStrategy::Auto => WaitStrategy::Event,
            w => w,
        }
    }
}

impl Default for Pipeline {
    fn default() -> Self {
        Self {
            mode: Mode::Lockstep,
            wait: WaitStrategy::Auto,
            spin_wait_us: default_spin_wait(),
            batch_wakeups: true,
            max_misses: 0,
            abort_after_consecutive_misses: default_abort_misses(),
            speed: default_speed(),
            plant_budget_us: default_budget(),
            watchdog_s: default_watchdog(),
            connect_timeout_s: default_connect(),
            lockstep: LockstepSettings::default(),
            realtime: RealtimeSettings::default(),
            controller: ControllerSlot::Builtin,
            attach_timeout_s: default_attach(),
            link: LinkSettings::default(),
        }
    }
}
