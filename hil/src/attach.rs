//! `DIR/attach.json`: everything an external controller needs to join a run (docs/wire.md).

use crate::run_result::{LaunchError, io_err};
use frame::Schedule;
use ipc::layout::layouts;
use ipc::{RunDomain, Topic, qos};
use scenario::{Mode, Scenario};
use serde::{Deserialize, Serialize};
use std::path::Path;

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
    pub run_id: ipc::RunId,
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

fn topic(t: Topic) -> TopicInfo {
    let l = layouts()
        .into_iter()
        .find(|l| l.service == Some(t.service()));
    TopicInfo {
        service: t.service().into(),
        event: t.event().into(),
        type_name: l.as_ref().map_or("", |l| l.type_name).into(),
        size: l.map_or(0, |l| l.size),
    }
}

/// Write `DIR/attach.json` for the run and say on stdout how to attach.
pub fn write(
    domain: &RunDomain,
    s: &Scenario,
    config: &Path,
    dir: &Path,
) -> Result<(), LaunchError> {
    let trim = s.trim()?;
    let sched = Schedule::of(s);
    let a = Attach {
        format: FORMAT.into(),
        run_id: domain.run_id(),
        mode: match s.pipeline.mode {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        }
        .into(),
        root_path: domain.root().display().to_string(),
        prefix: domain.prefix(),
        delivery: match s.pipeline.mode {
            Mode::Lockstep => "lossless",
            Mode::Realtime => "drop_oldest",
        }
        .into(),
        wakeup: match s.pipeline.wait_strategy() {
            // A spinning stage still notifies: to an attached process it is an event run.
            scenario::WaitStrategy::Auto
            | scenario::WaitStrategy::Event
            | scenario::WaitStrategy::Spin => "event",
            scenario::WaitStrategy::Poll => "poll",
            // Refused with an external controller (validation); listed for completeness.
            scenario::WaitStrategy::Futex => "futex",
        }
        .into(),
        measurement: topic(Topic::Measurement),
        command: topic(Topic::Command),
        base_period_s: s.base_period_s(),
        controller_period_s: s.rates.controller_period_s,
        decimation: sched.decimation,
        frames: sched.frames,
        scenario: config.display().to_string(),
        trim_state: trim.state.to_vec(),
        trim_control: trim.control.as_array(),
        subscriber_max_buffer_size: qos::MAX_BUFFER,
    };
    let path = dir.join("attach.json");
    let text = serde_json::to_string_pretty(&a).unwrap_or_default();
    runtime::files::write_replacing(&path, text + "\n").map_err(io_err("writing", &path))?;
    runtime::say!(
        "waiting up to {:.0} s for an external controller: attach with hil_client.attach({:?}) (see {})",
        s.pipeline.attach_timeout_s,
        dir.display().to_string(),
        path.display()
    );
    Ok(())
}
