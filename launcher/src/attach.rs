//! `DIR/attach.json` (its schema is `rundir::attach`), written for the run in the domain.

use crate::result::{LaunchError, io_err};
use frame::Schedule;
use ipc::layout::layouts;
use ipc::{RunDomain, Topic, qos};
use scenario::{Mode, Scenario};
use std::path::Path;

pub use rundir::attach::{Attach, FORMAT, TopicInfo};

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
