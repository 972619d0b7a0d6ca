//! The accounting of a run's measurements: for each, how many samples the run should have
//! given (one per frame, per controller frame, or per command frame, as the [`Schedule`]
//! says), how many it measured, and why each missing one is missing, each cause counted by
//! the process that knows it. `measured + explained = expected`, or the summary says how
//! many are unexplained; a late frame changes the counts, never that sum.

use crate::process::{InboxCounters, Report, StageReport};
use frame::{ControllerSlot, Mode, Process, Schedule};
use latency::Percentiles;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Why a measurement has no sample for a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Absence {
    /// The positions came after the plant's deadline: a missed frame has no turnaround
    /// and no actuator -> plant hop (the plant's count).
    DeadlineMiss,
    /// The sensor never got the frame's state: a newer one came first (its own count).
    SkippedBySensor,
    /// The controller never got the frame's measurement (its own count; it includes the
    /// frames the sensor skipped).
    SkippedByController,
    /// The actuator never got the frame's command (its own count; it includes what the
    /// stages before it skipped).
    SkippedByActuator,
    /// The plant host's link never got the controller frame's measurement, so it sent none
    /// (its own count).
    NotForwarded,
    /// The link sent the measurement and no command came back (its own counts).
    NoReply,
    /// An external controller sent no command for the frame (the command topic's gaps:
    /// the launcher cannot tell a frame it skipped from one lost on the way).
    NoCommand,
    /// The sample was made and never reached the launcher (its queue overflowed): the
    /// monitor's gaps on the topic beyond what its publisher skipped.
    LostBeforeLauncher,
    /// The run was aborted: the frames in flight when it stopped.
    Aborted,
}

/// One measurement's accounting.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Accounting {
    /// Samples the run should have given it.
    pub expected: u64,
    /// Samples in its histogram.
    pub measured: u64,
    /// The missing ones, by cause (causes with none left out).
    pub missing: BTreeMap<Absence, u64>,
    /// `expected - measured - explained`: 0 when every missing sample is explained;
    /// negative when more were measured than expected.
    pub unexplained: i64,
}

/// What the accounting is made from: the run's own counts, none derived from another.
pub struct Counts<'a> {
    /// The run's schedule.
    pub schedule: Schedule,
    /// Frames the plant ran.
    pub frames: u64,
    /// Whether the run completed.
    pub completed: bool,
    /// The latency histograms' counts, by measurement.
    pub latency: &'a BTreeMap<String, Percentiles>,
    /// The plant's deadline misses.
    pub misses: u64,
    /// Each process's report.
    pub reports: &'a BTreeMap<Process, Report>,
    /// Samples missing between received ones on each chain topic, as the launcher's monitor
    /// saw them (in the topic's own steps: a command topic of controller frames counts
    /// controller frames).
    pub topic_gaps: [u64; 4],
    /// The same for the link's timing samples (controller on another host).
    pub link_gaps: u64,
}

impl Counts<'_> {
    fn inbox(&self, p: Process) -> InboxCounters {
        self.reports.get(&p).map(|r| r.inbox).unwrap_or_default()
    }

    fn link(&self) -> (u64, u64) {
        match self.reports.get(&Process::Link).map(|r| &r.extra) {
            Some(StageReport::Link(l)) => (l.frames_sent, l.frames_received),
            _ => (0, 0),
        }
    }

    fn measured(&self, name: &str) -> u64 {
        self.latency.get(name).map_or(0, |p| p.count)
    }
}

/// A measurement, the samples it expects, and the causes that may explain missing ones, in
/// the order they are charged.
type Row = (&'static str, u64, Vec<(Absence, u64)>);

/// The accounting of every measurement the run's configuration makes.
pub fn account(c: &Counts) -> BTreeMap<String, Accounting> {
    use Absence::*;
    let s = &c.schedule;
    // An aborted run's rebuilt frames lag the chain: the plant started frames the monitor
    // could not finish rebuilding, and a stage may have measured them (the controller's
    // step of a frame whose positions never came back). Every frame a chain process
    // handled is expected; what it did not measure of them is the abort's.
    let frames = if c.completed {
        c.frames
    } else {
        Process::CHAIN
            .iter()
            .filter_map(|p| c.reports.get(p).map(|r| r.frames))
            .fold(c.frames, u64::max)
    };
    let controller_frames = frames.div_ceil(s.decimation);
    let command_frames = frames.div_ceil(s.command_step());
    let [state_gaps, meas_gaps, cmd_gaps, surf_gaps] = c.topic_gaps;
    let sensor = c.inbox(Process::Sensor);
    let actuator = c.inbox(Process::Actuator);
    let mut rows: Vec<Row> = Vec::new();

    // The plant's own: every frame, carried in the next state.
    for name in ["turnaround", "hop_actuator_plant"] {
        rows.push((
            name,
            frames,
            vec![(DeadlineMiss, c.misses), (LostBeforeLauncher, state_gaps)],
        ));
    }
    rows.push((
        "compute_plant",
        frames,
        vec![(LostBeforeLauncher, state_gaps)],
    ));
    if s.mode == Mode::Realtime {
        rows.push((
            "wake_late_plant",
            frames,
            vec![(LostBeforeLauncher, state_gaps)],
        ));
    }
    // The sensor's: every frame it got.
    let sensor_lost = meas_gaps.saturating_sub(sensor.skipped);
    for name in ["hop_plant_sensor", "compute_sensor"] {
        rows.push((
            name,
            frames,
            vec![
                (SkippedBySensor, sensor.skipped),
                (LostBeforeLauncher, sensor_lost),
            ],
        ));
    }
    // The controller slot's.
    match s.controller {
        ControllerSlot::Builtin => {
            let ctl = c.inbox(Process::Controller);
            // A command the controller made is in the command topic's gaps only if lost.
            let lost = cmd_gaps.saturating_sub(ctl.skipped_inputs);
            rows.push((
                "hop_sensor_controller",
                command_frames,
                vec![
                    (SkippedByController, ctl.skipped_inputs),
                    (LostBeforeLauncher, lost),
                ],
            ));
            rows.push((
                "compute_controller",
                controller_frames,
                vec![
                    (SkippedByController, ctl.skipped_steps),
                    (LostBeforeLauncher, lost),
                ],
            ));
        }
        ControllerSlot::External => {
            for name in ["hop_sensor_controller", "compute_controller"] {
                rows.push((name, controller_frames, vec![(NoCommand, cmd_gaps)]));
            }
        }
        ControllerSlot::Remote => {
            let link = c.inbox(Process::Link);
            let (sent, received) = c.link();
            let no_reply = sent.saturating_sub(received);
            let upstream = link.skipped_steps + no_reply;
            rows.push((
                "hop_sensor_link",
                controller_frames,
                vec![
                    (NotForwarded, link.skipped_steps),
                    (NoReply, no_reply),
                    (LostBeforeLauncher, cmd_gaps.saturating_sub(upstream)),
                ],
            ));
            for name in [
                "link_rtt",
                "link_network",
                "hop_link_controller",
                "hop_controller_link",
                "compute_controller",
            ] {
                rows.push((
                    name,
                    controller_frames,
                    vec![
                        (NotForwarded, link.skipped_steps),
                        (NoReply, no_reply),
                        (LostBeforeLauncher, c.link_gaps.saturating_sub(upstream)),
                    ],
                ));
            }
        }
    }
    // The actuator's: the positions of every frame it stepped; the hop in on the frames it
    // waits for a command.
    let actuator_lost = surf_gaps.saturating_sub(actuator.skipped);
    let hop_in = match s.controller {
        ControllerSlot::Remote => "hop_link_actuator",
        _ => "hop_controller_actuator",
    };
    rows.push((
        hop_in,
        command_frames,
        vec![
            (SkippedByActuator, actuator.skipped_inputs),
            (LostBeforeLauncher, actuator_lost),
        ],
    ));
    rows.push((
        "compute_actuator",
        frames,
        vec![
            (SkippedByActuator, actuator.skipped),
            (LostBeforeLauncher, actuator_lost),
        ],
    ));

    rows.into_iter()
        .map(|(name, expected, causes)| {
            let measured = c.measured(name);
            let mut missing: BTreeMap<Absence, u64> = BTreeMap::new();
            // A cause explains no more than is missing: the gaps of a topic may cover
            // samples of another measurement on it.
            let mut left = expected.saturating_sub(measured);
            for (cause, n) in causes {
                let n = n.min(left);
                if n > 0 {
                    *missing.entry(cause).or_insert(0) += n;
                    left -= n;
                }
            }
            if !c.completed && left > 0 {
                missing.insert(Aborted, left);
                left = 0;
            }
            let unexplained = if measured > expected {
                -((measured - expected) as i64)
            } else {
                left as i64
            };
            (
                name.to_string(),
                Accounting {
                    expected,
                    measured,
                    missing,
                    unexplained,
                },
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schedule(mode: Mode, controller: ControllerSlot) -> Schedule {
        let mut s = scenario::builtin("case1").unwrap();
        s.pipeline.mode = mode;
        s.pipeline.controller = controller;
        Schedule::of(&s)
    }

    fn latency(counts: &[(&str, u64)]) -> BTreeMap<String, Percentiles> {
        counts
            .iter()
            .map(|(n, c)| {
                let mut h = latency::histogram();
                for _ in 0..*c {
                    h.record(1000).unwrap();
                }
                (n.to_string(), Percentiles::of(&h))
            })
            .collect()
    }

    fn report(p: Process, inbox: InboxCounters) -> Report {
        Report {
            process: p,
            status: crate::run::ReportStatus::Completed,
            error: None,
            frames: 0,
            inbox,
            warnings: Vec::new(),
            cpu_s: Default::default(),
            placement: Default::default(),
            extra: StageReport::None,
        }
    }

    /// A real-time run of 3000 frames in which the sensor skipped two frames, one of them
    /// a controller frame (a queue overflowed), and the plant missed five deadlines: every
    /// measurement adds up, and each missing sample has its cause.
    #[test]
    fn skipped_frames_and_misses_explain_every_missing_sample() {
        let skips = InboxCounters {
            skipped: 2,
            skipped_inputs: 2,
            skipped_steps: 2,
            ..InboxCounters::default()
        };
        let ctl_skips = InboxCounters {
            skipped_steps: 1,
            ..skips
        };
        let reports: BTreeMap<Process, Report> = [
            (Process::Sensor, report(Process::Sensor, skips)),
            (Process::Controller, report(Process::Controller, ctl_skips)),
            (Process::Actuator, report(Process::Actuator, skips)),
        ]
        .into_iter()
        .collect();
        let lat = latency(&[
            ("turnaround", 2995),
            ("hop_actuator_plant", 2995),
            ("compute_plant", 3000),
            ("wake_late_plant", 3000),
            ("hop_plant_sensor", 2998),
            ("compute_sensor", 2998),
            ("hop_sensor_controller", 2998),
            ("compute_controller", 299),
            ("hop_controller_actuator", 2998),
            ("compute_actuator", 2998),
        ]);
        let counts = Counts {
            schedule: schedule(Mode::Realtime, ControllerSlot::Builtin),
            frames: 3000,
            completed: true,
            latency: &lat,
            misses: 5,
            reports: &reports,
            topic_gaps: [0, 2, 2, 2],
            link_gaps: 0,
        };
        let a = account(&counts);
        assert_eq!(a.len(), 10);
        for (name, row) in &a {
            assert_eq!(row.unexplained, 0, "{name}: {row:?}");
            assert_eq!(
                row.measured + row.missing.values().sum::<u64>(),
                row.expected,
                "{name}"
            );
        }
        assert_eq!(a["compute_controller"].expected, 300);
        assert_eq!(
            a["compute_controller"].missing,
            [(Absence::SkippedByController, 1)].into_iter().collect()
        );
        assert_eq!(a["turnaround"].missing[&Absence::DeadlineMiss], 5);
        assert_eq!(a["hop_plant_sensor"].missing[&Absence::SkippedBySensor], 2);

        // A controller step that went missing with no count to explain it is unexplained,
        // not hidden.
        let lat = latency(&[("compute_controller", 296)]);
        let a = account(&Counts {
            latency: &lat,
            ..counts
        });
        assert_eq!(a["compute_controller"].unexplained, 3);
        assert_eq!(a["compute_plant"].unexplained, 3000, "nothing measured");
    }

    /// The launcher's monitor missed samples its publisher made: they are lost before the
    /// launcher, beyond what the publisher skipped; an aborted run's remainder is its own.
    #[test]
    fn losses_on_the_way_to_the_launcher_and_aborts_are_told_apart() {
        let reports = BTreeMap::new();
        let lat = latency(&[
            ("turnaround", 1000),
            ("hop_actuator_plant", 1000),
            ("compute_plant", 1000),
            ("hop_plant_sensor", 990),
            ("compute_sensor", 990),
            ("hop_sensor_controller", 100),
            ("compute_controller", 100),
            ("hop_controller_actuator", 100),
            ("compute_actuator", 1000),
        ]);
        let counts = Counts {
            schedule: schedule(Mode::Lockstep, ControllerSlot::Builtin),
            frames: 1000,
            completed: true,
            latency: &lat,
            misses: 0,
            reports: &reports,
            topic_gaps: [0, 10, 0, 0],
            link_gaps: 0,
        };
        let a = account(&counts);
        assert_eq!(
            a["hop_plant_sensor"].missing,
            [(Absence::LostBeforeLauncher, 10)].into_iter().collect()
        );
        assert!(a.values().all(|r| r.unexplained == 0), "{a:?}");
        let a = account(&Counts {
            completed: false,
            topic_gaps: [0; 4],
            ..counts
        });
        assert_eq!(a["hop_plant_sensor"].missing[&Absence::Aborted], 10);
        assert!(a.values().all(|r| r.unexplained == 0));
    }

    /// A real-time run aborted when a stopped stage stalled the plant: the monitor rebuilt
    /// 590 frames, the plant ran 596 and the controller had computed the step of frame 590
    /// (60 steps): that step is expected, not a surplus, and the frames the plant ran but
    /// nobody measured are the abort's.
    #[test]
    fn an_aborted_run_expects_the_frames_in_flight_when_it_stopped() {
        let mut plant = report(Process::Plant, InboxCounters::default());
        plant.frames = 596;
        let reports: BTreeMap<Process, Report> = [(Process::Plant, plant)].into_iter().collect();
        let lat = latency(&[
            ("turnaround", 590),
            ("hop_actuator_plant", 590),
            ("compute_plant", 596),
            ("wake_late_plant", 596),
            ("hop_plant_sensor", 591),
            ("compute_sensor", 591),
            ("hop_sensor_controller", 591),
            ("compute_controller", 60),
            ("hop_controller_actuator", 590),
            ("compute_actuator", 590),
        ]);
        let a = account(&Counts {
            schedule: schedule(Mode::Realtime, ControllerSlot::Builtin),
            frames: 590,
            completed: false,
            latency: &lat,
            misses: 0,
            reports: &reports,
            topic_gaps: [0; 4],
            link_gaps: 0,
        });
        for (name, row) in &a {
            assert_eq!(row.unexplained, 0, "{name}: {row:?}");
        }
        assert_eq!(a["compute_controller"].expected, 60);
        assert_eq!(a["compute_sensor"].missing[&Absence::Aborted], 5);
    }
}
