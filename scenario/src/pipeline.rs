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
    /// Sleep on an iceoryx2 event until the publisher notifies (no CPU while waiting).
    #[default]
    Event,
    /// Poll the queue, yielding the CPU between polls (lockstep only: a measurement and
    /// throughput option that trades CPU for hop latency).
    Poll,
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
}

impl<T: Copy> PerProcess<T> {
    /// The value for a process (none for the recorder, which is not in the chain).
    pub fn get(&self, process: Process) -> Option<T> {
        match process {
            Process::Plant => self.plant,
            Process::Sensor => self.sensor,
            Process::Controller => self.controller,
            Process::Actuator => self.actuator,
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
        }
    }

    /// Position in the chain (0 plant .. 3 actuator; 4 the recorder), the process number of
    /// its stats samples.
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

/// Scheduling of the real-time mode (lockstep runs unpinned at the default policy: it
/// keeps every core busy, and FIFO tasks that saturate a core get throttled).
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
}

fn yes() -> bool {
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
    }
}
fn default_priorities() -> PerProcess<u8> {
    PerProcess {
        plant: Some(80),
        sensor: Some(77),
        controller: Some(78),
        actuator: Some(79),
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
    /// Deadline misses allowed for a passing verdict.
    #[serde(default)]
    pub max_misses: u64,
    /// Real-time: consecutive misses after which the run aborts (a stage stopped answering).
    #[serde(default = "default_abort_misses")]
    pub abort_after_consecutive_misses: u64,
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
}

fn default_attach() -> f64 {
    60.0
}

fn default_abort_misses() -> u64 {
    200
}
fn default_budget() -> f64 {
    100.0
}
fn default_watchdog() -> f64 {
    5.0
}
fn default_connect() -> f64 {
    10.0
}

impl Default for Pipeline {
    fn default() -> Self {
        Self {
            mode: Mode::Lockstep,
            wait: WaitStrategy::Event,
            max_misses: 0,
            abort_after_consecutive_misses: default_abort_misses(),
            plant_budget_us: default_budget(),
            watchdog_s: default_watchdog(),
            connect_timeout_s: default_connect(),
            realtime: RealtimeSettings::default(),
            controller: ControllerSlot::Builtin,
            attach_timeout_s: default_attach(),
        }
    }
}
