//! `DIR/attach.json` (its schema is `rundir::attach`), written for the run in the domain.

use crate::result::{LaunchError, io_err};
use frame::Schedule;
use ipc::layout::layouts;
use ipc::{RunDomain, Topic, qos};
use scenario::{Mode, Scenario};
use std::path::Path;

pub use rundir::attach::{Attach, CommandChannel, FORMAT, ReferenceTable, TopicInfo};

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

/// The command channels of `s`: the model's limits and signs, the actuators' rate limits.
pub fn command_channels(s: &Scenario) -> Vec<CommandChannel> {
    let rates = report::metrics::rate_limits_in_force(s);
    (0..4)
        .map(|i| {
            let (min, max) = f16_model::CONTROL_LIMITS.range[i];
            CommandChannel {
                name: f16_model::CONTROL_NAMES[i].into(),
                min,
                max,
                rate_limit_per_s: if i == 0 { None } else { rates[i - 1] },
                positive: f16_model::CONTROL_SIGNS[i].into(),
            }
        })
        .collect()
}

/// The reference of `s` at every controller frame, from its trim state.
pub fn reference_table(s: &Scenario, trim_state: &[f64; 13]) -> ReferenceTable {
    let points = reference::Reference::of_run(s, trim_state);
    ReferenceTable {
        signals: ["alpha_rad", "beta_rad", "phi_rad"].map(String::from),
        command_rad: points.iter().map(|p| p.command_rad).collect(),
        filtered_rad: points.iter().map(|p| p.filtered_rad).collect(),
    }
}

/// Remove an earlier run's `DIR/attach.json`, so that no client attaches to it while this
/// run starts (the default output directories are reused run after run).
pub fn remove_stale(dir: &Path) {
    let _ = std::fs::remove_file(dir.join("attach.json"));
}

/// Write `DIR/attach.json` for the run (atomically: a client never reads half a file).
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
        launcher_pid: std::process::id(),
        states: f16_model::STATE_NAMES.map(String::from).to_vec(),
        commands: command_channels(s),
        reference: reference_table(s, &trim.state),
        placement: (s.pipeline.mode == Mode::Realtime).then(|| {
            let rt = &s.pipeline.realtime;
            rundir::attach::Placement {
                core: rt.cores.get(frame::Process::Controller),
                fifo_priority: rt.fifo_priority.get(frame::Process::Controller),
                lock_memory: rt.lock_memory,
                timer_slack_ns: rt.timer_slack_ns,
            }
        }),
    };
    let path = dir.join("attach.json");
    let tmp = dir.join(".attach.json.tmp");
    let text = serde_json::to_string_pretty(&a).unwrap_or_default();
    runtime::files::write_replacing(&tmp, text + "\n").map_err(io_err("writing", &tmp))?;
    std::fs::rename(&tmp, &path).map_err(io_err("renaming into", &path))?;
    Ok(())
}

/// How to attach to the run writing into `dir`, for the console.
pub fn how_to_attach(s: &Scenario, dir: &Path) -> String {
    format!(
        "waiting up to {:.0} s for an external controller: attach with hil_client.attach({:?}) (see {})",
        s.pipeline.attach_timeout_s,
        dir.display().to_string(),
        dir.join("attach.json").display()
    )
}
