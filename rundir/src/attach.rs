//! `DIR/attach.json`: everything an external controller needs to join a run
//! (docs/wire.md). The launcher writes it; `hil_client` (Python) and tools read it.

use crate::id::RunId;
use serde::{Deserialize, Serialize};

/// The format tag of `attach.json`.
pub const FORMAT: &str = "hil-attach/1";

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
}
