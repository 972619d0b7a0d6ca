//! `DIR/attach.json`: everything an external controller needs to join a run and fly it
//! (docs/wire.md): where the run is, its topics and timing, what the signals mean (units,
//! limits, signs) and the scenario's reference at every controller frame. The launcher
//! writes it; the clients (`hil-client` in Rust and C, `hil_client` in Python) read it.

use crate::id::RunId;
use serde::{Deserialize, Serialize};

/// The format tag of `attach.json`.
/// Version 2 added `launcher_pid`, `states`, `commands`, `reference` and `placement`.
pub const FORMAT: &str = "hil-attach/2";

/// One topic an external controller uses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicInfo {
    /// The publish-subscribe service.
    pub service: String,
    /// Its event service (publishers notify it after sending, receivers sleep on it).
    pub event: String,
    /// The payload's iceoryx2 type name.
    pub type_name: String,
    /// The payload's size [bytes].
    pub size: usize,
}

/// One command channel, as the run's actuators take it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandChannel {
    /// Name with unit (`throttle`, `elevator_deg`, `aileron_deg`, `rudder_deg`).
    pub name: String,
    /// Smallest value accepted.
    pub min: f64,
    /// Largest value accepted. A command outside `min ..= max`, or not finite, aborts the
    /// run naming the controller, the frame and the channel.
    pub max: f64,
    /// The rate limit of the actuator in force [unit/s], if any (the surface moves no
    /// faster, whatever is commanded).
    pub rate_limit_per_s: Option<f64>,
    /// What a positive value does (the sign convention).
    pub positive: String,
}

/// The scenario's reference at every controller frame: row i is controller frame
/// `i * decimation`. Known before the run starts (a schedule, not a signal), so it is
/// here rather than in a sample: no layout changes, and a controller may look ahead.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceTable {
    /// The three tracked signals, in row order: `alpha_rad`, `beta_rad`, `phi_rad`.
    pub signals: [String; 3],
    /// The scenario's commanded values (its `[manoeuvre]` steps).
    pub command_rad: Vec<[f64; 3]>,
    /// The built-in law's command filter's output: what tracking is measured against, for
    /// the built-in and an external controller alike.
    pub filtered_rad: Vec<[f64; 3]>,
}

/// Where and how the built-in controller would run in this run (real time only): a
/// client that places itself alike (`Session::place_like_builtin` in both clients) is
/// measured on the same terms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Placement {
    /// CPU core (the chain's), if the scenario pins the controller.
    pub core: Option<usize>,
    /// SCHED_FIFO priority, if the scenario gives the controller one.
    pub fifo_priority: Option<u8>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE).
    pub lock_memory: bool,
    /// Timer slack [ns] (prctl PR_SET_TIMERSLACK).
    pub timer_slack_ns: u64,
}

/// `attach.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attach {
    /// Always [`FORMAT`].
    pub format: String,
    /// The run id (16 hex digits), stamped into every sample's header.
    pub run_id: RunId,
    /// `lockstep` or `realtime`.
    pub mode: String,
    /// iceoryx2's root path of the run (its `global.root_path`).
    pub root_path: String,
    /// iceoryx2's file prefix of the run (its `global.prefix`).
    pub prefix: String,
    /// `lossless` (lockstep: publish with backpressure `RetryUntilDelivered`) or
    /// `drop_oldest` (real time: `DiscardData`).
    pub delivery: String,
    /// `event` (notify after each send, sleep on the listener) or `poll`.
    pub wakeup: String,
    /// The measurement topic: subscribe to it.
    pub measurement: TopicInfo,
    /// The command topic: publish on it, for controller frames only.
    pub command: TopicInfo,
    /// Base period [s].
    pub base_period_s: f64,
    /// Controller period [s].
    pub controller_period_s: f64,
    /// Base frames per controller period: frame k is a controller frame when
    /// `k % decimation == 0`.
    pub decimation: u64,
    /// Frames in the run.
    pub frames: u64,
    /// The run's resolved scenario (TOML).
    pub scenario: String,
    /// The initial trim: the 13 states (model order and units) and
    /// `[throttle, elevator_deg, aileron_deg, rudder_deg]`.
    pub trim_state: Vec<f64>,
    /// The trim controls.
    pub trim_control: [f64; 4],
    /// Largest subscriber queue a client may ask for.
    pub subscriber_max_buffer_size: usize,
    /// The launcher's process id: a client checks that it is alive (and that `root_path`
    /// exists) before it trusts the file.
    pub launcher_pid: u32,
    /// The 13 measured states' names with units, in `measured` order.
    pub states: Vec<String>,
    /// The 4 command channels, in `command` order.
    pub commands: Vec<CommandChannel>,
    /// The scenario's reference per controller frame.
    pub reference: ReferenceTable,
    /// The built-in controller's placement (real time; none in lockstep).
    pub placement: Option<Placement>,
}
