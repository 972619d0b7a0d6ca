//! Which stage stopped the chain, when nothing progresses: decided from what each stage is
//! doing, not from which output lags most.
//!
//! Frame counters alone mislead. A lockstep stage publishes a batch and wakes the next one
//! only when it sleeps, and iceoryx2 delivers a sample to one subscriber after another: a
//! stage stopped between publishing and waking, or between delivering to the launcher and
//! to the next stage, leaves that next stage asleep and behind, though it is only waiting.
//! So the attribution takes, in order:
//!
//! 1. a chain process that is **stopped** (`T` or `t` in `/proc/<pid>/stat`: SIGSTOP, a
//!    debugger): it cannot answer, whatever the counters say;
//! 2. a stage whose **input has arrived** (its predecessor's output covers the frame it
//!    needs) and whose output has not. A waiting stage looks at its queue at least every
//!    50 ms, so after the watchdog's second a live stage with its input has taken it. If
//!    that stage is known to be asleep, the sample never reached its queue: its publisher
//!    stopped while sending, and is named instead when its own state is unknown (an external
//!    controller; the launcher sees no process of it);
//! 3. otherwise the stage whose output lags (a fallback for views the rules above cannot
//!    read, such as a monitor that lost samples).
//!
//! Pure: the launcher reads the process states and the monitor's [`TopicSeen`] and asks
//! here, so every interleaving can be tested without a run.

use crate::TopicSeen;
use frame::{Process, Schedule};
use ipc::Topic;

/// What a process is doing, from the state letter of `/proc/<pid>/stat`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProcState {
    /// `R`: running or runnable (computing, spinning).
    Running,
    /// `S`: asleep, interruptibly (a stage waiting for its input sleeps so).
    Sleeping,
    /// `D`: in uninterruptible wait (usually I/O).
    DiskWait,
    /// `T` or `t`: stopped by a signal or a tracer.
    Stopped,
    /// `Z` or `X`: exited, not yet reaped.
    Dead,
    /// Any other letter (`I`, `W`, `P`, ...).
    Other(char),
}

impl ProcState {
    /// From the text of `/proc/<pid>/stat`: the letter after the command name's closing
    /// parenthesis (the name itself may hold spaces and parentheses).
    pub fn from_stat(text: &str) -> Option<Self> {
        let rest = &text[text.rfind(')')? + 1..];
        let letter = rest.trim_start().chars().next()?;
        Some(match letter {
            'R' => Self::Running,
            'S' => Self::Sleeping,
            'D' => Self::DiskWait,
            'T' | 't' => Self::Stopped,
            'Z' | 'X' => Self::Dead,
            c => Self::Other(c),
        })
    }

    /// The state of process `pid` now (`None`: no such process, or no `/proc`).
    pub fn of_pid(pid: u32) -> Option<Self> {
        let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        Self::from_stat(&text)
    }
}

/// Why a stage is the one not answering.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Evidence {
    /// Its process is stopped.
    Stopped,
    /// Its input for `frame` is there (on `input`) and its output for that frame is not.
    InputArrived {
        /// The topic it reads.
        input: &'static str,
        /// The frame whose input arrived.
        frame: u64,
        /// What its process was doing, where known.
        state: Option<ProcState>,
    },
    /// Its successor sleeps with this stage's sample of `frame` on `output` missing from
    /// its queue, though the launcher received it: the stage stopped while sending.
    StoppedSending {
        /// The topic it publishes.
        output: &'static str,
        /// The frame of the sample the successor lacks.
        frame: u64,
        /// The successor, asleep.
        successor: Process,
    },
    /// Nothing above applies; its output covers the fewest frames.
    Lags {
        /// The first frame its output does not cover.
        frame: u64,
    },
}

/// The stage that stopped the chain, and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stall {
    /// The stage.
    pub stage: Process,
    /// Why it is the one.
    pub evidence: Evidence,
}

impl Stall {
    /// Why, for people, with `name` naming a stage (the caller knows what fills the
    /// controller slot): "its process is stopped (SIGSTOP or a debugger)".
    pub fn explain(&self, name: impl Fn(Process) -> String) -> String {
        match self.evidence {
            Evidence::Stopped => "its process is stopped (SIGSTOP or a debugger)".into(),
            Evidence::InputArrived {
                input,
                frame,
                state,
            } => {
                let doing = match state {
                    Some(ProcState::Running) => ", and it is running without publishing",
                    Some(ProcState::DiskWait) => ", and it is blocked in the kernel",
                    Some(ProcState::Sleeping) => ", and it is asleep",
                    _ => "",
                };
                format!(
                    "its input ({input} of frame {frame}) has arrived, its output has not{doing}"
                )
            }
            Evidence::StoppedSending {
                output,
                frame,
                successor,
            } => format!(
                "{} sleeps without its {output} of frame {frame}, which the launcher received: it stopped while sending",
                name(successor)
            ),
            Evidence::Lags { frame } => {
                format!("its output stops before frame {frame}, the earliest of the chain")
            }
        }
    }
}

/// The name of the topic chain stage `i` reads: its predecessor's output.
fn input(i: usize) -> &'static str {
    Topic::CHAIN[(i + 3) % 4].name()
}

/// The stage that stopped the chain, from what the monitor saw of each chain topic (`seen`,
/// in chain order: topic i is published by stage i) and the state of each stage's process
/// where the launcher knows it (`states`, in chain order).
pub fn stuck_stage(
    schedule: &Schedule,
    seen: &[TopicSeen; 4],
    states: &[Option<ProcState>; 4],
) -> Stall {
    let step = schedule.command_step();
    // The first frame each stage's output does not cover yet (a command covers the frames
    // up to the next one).
    let covers = |i: usize| {
        if Topic::CHAIN[i] == Topic::Command {
            step
        } else {
            1
        }
    };
    let next: [u64; 4] = std::array::from_fn(|i| seen[i].latest.map_or(0, |f| f + covers(i)));
    // The frame whose input stage i needs for its next output, and whether it is there.
    let needs = |i: usize| -> (u64, bool) {
        match i {
            // x(t_{k+1}) needs frame k's positions; the first state needs nothing.
            0 => (
                next[0].saturating_sub(1),
                next[0] == 0 || next[3] >= next[0],
            ),
            1 => (next[1], next[0] > next[1]),
            2 => (next[2], next[1] > next[2]),
            _ => {
                let wanted = schedule.command_frame(next[3]);
                (wanted, seen[2].latest.is_some_and(|c| c >= wanted))
            }
        }
    };
    if let Some(i) = (0..4).find(|&i| states[i] == Some(ProcState::Stopped)) {
        return Stall {
            stage: Process::CHAIN[i],
            evidence: Evidence::Stopped,
        };
    }
    // A stage that is not asleep beats one that is: a live stage asleep with its input
    // queued is the rarer story (its input never reached its queue).
    let pick = (0..4)
        .filter(|&i| needs(i).1)
        .min_by_key(|&i| (states[i] == Some(ProcState::Sleeping), next[i]));
    if let Some(i) = pick {
        let pred = (i + 3) % 4;
        if states[i] == Some(ProcState::Sleeping) && states[pred].is_none() {
            return Stall {
                stage: Process::CHAIN[pred],
                evidence: Evidence::StoppedSending {
                    output: Topic::CHAIN[pred].name(),
                    frame: needs(i).0,
                    successor: Process::CHAIN[i],
                },
            };
        }
        return Stall {
            stage: Process::CHAIN[i],
            evidence: Evidence::InputArrived {
                input: input(i),
                frame: needs(i).0,
                state: states[i],
            },
        };
    }
    let i = (0..4).min_by_key(|&i| next[i]).unwrap_or(0);
    Stall {
        stage: Process::CHAIN[i],
        evidence: Evidence::Lags { frame: next[i] },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use frame::{ControllerSlot, Mode};

    fn schedule(mode: Mode, controller: ControllerSlot) -> Schedule {
        let mut s = scenario::builtin("case1").unwrap();
        s.pipeline.mode = mode;
        s.pipeline.controller = controller;
        Schedule::of(&s)
    }

    /// What the launcher sees when the chain has run every frame before `k` through all
    /// four stages (the lockstep actuator ahead to the end of the controller period).
    fn through(sch: &Schedule, k: u64) -> [TopicSeen; 4] {
        let mut seen: [TopicSeen; 4] = Default::default();
        let mut last = [None; 4];
        for f in 0..k {
            last[0] = Some(f);
            last[1] = Some(f);
            if sch.publishes(Process::Controller, f) {
                last[2] = Some(f);
            }
            last[3] = Some(f);
        }
        // The actuator steps on to the frame before the next command at once.
        if let (Some(c), Some(s)) = (last[2], last[3]) {
            last[3] = Some(s.max(c + sch.command_step() - 1));
        }
        for i in 0..4 {
            seen[i].latest = last[i];
        }
        seen
    }

    const ALL_ASLEEP: [Option<ProcState>; 4] = [Some(ProcState::Sleeping); 4];

    /// Stage `i` stopped after publishing frame `k`'s output to the launcher but before
    /// its successor took it (not woken yet, or not delivered to yet), for each stage and
    /// mode. The old rule (the lowest output) named the successor, asleep behind it.
    #[test]
    fn a_stage_stopped_between_publishing_and_waking_is_named_for_each_stage() {
        for mode in [Mode::Lockstep, Mode::Realtime] {
            let sch = schedule(mode, ControllerSlot::Builtin);
            let k = 50_610;
            for i in 0..4 {
                let mut seen = through(&sch, k);
                // Stage i published frame k's output (the plant x(t_k); the sensor its
                // measurement; the controller its command; the actuator the positions of
                // the frame after those it had), the next stage did not take it yet.
                for j in 0..=i {
                    let f = match j {
                        3 => seen[3].latest.unwrap() + 1,
                        _ => k,
                    };
                    seen[j].latest = Some(f);
                }
                let mut states = ALL_ASLEEP;
                states[i] = Some(ProcState::Stopped);
                let stall = stuck_stage(&sch, &seen, &states);
                assert_eq!(stall.stage, Process::CHAIN[i], "{mode:?} stage {i}");
                assert_eq!(stall.evidence, Evidence::Stopped);
                // The frame counters alone point at the successor.
                let unknown_state = stuck_stage(&sch, &seen, &[None; 4]);
                assert_eq!(
                    unknown_state.stage,
                    Process::CHAIN[(i + 1) % 4],
                    "{mode:?} stage {i}: {unknown_state:?}"
                );
            }
        }
    }

    /// A stage hung in its step (spinning, or blocked) after its input arrived, the others
    /// asleep waiting: named from its input, whatever its process state says.
    #[test]
    fn a_stage_hung_with_its_input_is_named_for_each_stage() {
        for mode in [Mode::Lockstep, Mode::Realtime] {
            let sch = schedule(mode, ControllerSlot::Builtin);
            let k = 1230;
            for i in 0..4 {
                let mut seen = through(&sch, k);
                // Everything upstream of stage i published frame k; stage i did not.
                for j in 0..i {
                    seen[j].latest = Some(k);
                }
                for st in [ProcState::Running, ProcState::DiskWait, ProcState::Sleeping] {
                    let mut states = ALL_ASLEEP;
                    states[i] = Some(st);
                    let stall = stuck_stage(&sch, &seen, &states);
                    assert_eq!(stall.stage, Process::CHAIN[i], "{mode:?} {i} {st:?}");
                    assert!(
                        matches!(stall.evidence, Evidence::InputArrived { input, .. } if input == super::input(i)),
                        "{stall:?}"
                    );
                }
            }
        }
    }

    /// An external controller (no process the launcher knows) stopped after the launcher
    /// got its command but before the actuator did: the actuator sleeps with an input the
    /// launcher saw, so the controller is named, not the actuator.
    #[test]
    fn an_external_controller_stopped_while_sending_is_named() {
        let sch = schedule(Mode::Lockstep, ControllerSlot::External);
        let mut seen = through(&sch, 500);
        seen[0].latest = Some(500);
        seen[1].latest = Some(500);
        seen[2].latest = Some(500);
        let states = [
            Some(ProcState::Sleeping),
            Some(ProcState::Sleeping),
            None,
            Some(ProcState::Sleeping),
        ];
        let stall = stuck_stage(&sch, &seen, &states);
        assert_eq!(stall.stage, Process::Controller);
        assert!(matches!(
            stall.evidence,
            Evidence::StoppedSending {
                frame: 500,
                successor: Process::Actuator,
                ..
            }
        ));
        // Hung in its compute instead: its measurement arrived, its command did not.
        seen[2].latest = Some(490);
        let stall = stuck_stage(&sch, &seen, &states);
        assert_eq!(stall.stage, Process::Controller);
        assert!(matches!(
            stall.evidence,
            Evidence::InputArrived { frame: 500, .. }
        ));
    }

    /// In real time the plant goes on when a stage stops: the stage whose input keeps
    /// arriving is the one, for each downstream stage.
    #[test]
    fn in_real_time_the_plant_runs_on_and_the_stopped_stage_is_named() {
        let sch = schedule(Mode::Realtime, ControllerSlot::Builtin);
        for i in 1..4 {
            let mut seen = through(&sch, 2000);
            for j in 0..i {
                seen[j].latest = Some(2400);
            }
            let stall = stuck_stage(&sch, &seen, &ALL_ASLEEP);
            assert_eq!(stall.stage, Process::CHAIN[i], "{i}");
        }
    }

    #[test]
    fn the_state_letter_is_read_after_the_command_name() {
        let stat = "1234 (plant (x) proc) T 1 1234 1234 0 -1 4194560 0 0";
        assert_eq!(ProcState::from_stat(stat), Some(ProcState::Stopped));
        assert_eq!(
            ProcState::from_stat("7 (sensor-proc) S 1"),
            Some(ProcState::Sleeping)
        );
        assert_eq!(ProcState::from_stat("7 (a) t 1"), Some(ProcState::Stopped));
        assert_eq!(
            ProcState::from_stat("7 (a) I 1"),
            Some(ProcState::Other('I'))
        );
        assert_eq!(ProcState::from_stat("garbage"), None);
    }

    /// The state of a real process: asleep, then stopped by SIGSTOP, then gone.
    #[test]
    fn a_sleeping_and_a_stopped_process_are_told_apart() {
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        let pid = child.id();
        let settle = |want: ProcState| {
            let t = std::time::Instant::now();
            while ProcState::of_pid(pid) != Some(want) && t.elapsed().as_secs() < 5 {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            ProcState::of_pid(pid)
        };
        assert_eq!(settle(ProcState::Sleeping), Some(ProcState::Sleeping));
        let stop = std::process::Command::new("kill")
            .args(["-STOP", &pid.to_string()])
            .status()
            .unwrap();
        assert!(stop.success());
        assert_eq!(settle(ProcState::Stopped), Some(ProcState::Stopped));
        child.kill().unwrap();
        child.wait().unwrap();
        assert_eq!(ProcState::of_pid(pid), None, "reaped: no such process");
    }
}
