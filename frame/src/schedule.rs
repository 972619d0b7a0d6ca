//! Which stage acts, waits for its input and publishes on which frame, per mode. The
//! in-process chain, the process loops and the monitor that rebuilds frames all ask here.

use crate::Process;
use scenario::{ControllerSlot, Mode, Scenario};

/// The frame schedule of one run.
///
/// Every stage runs every frame except the controller, which runs on controller frames
/// (k mod decimation = 0). What crosses the controller's two topics depends on the mode:
///
/// - real time: the controller publishes the command in force on every frame and the
///   actuator waits for it every frame, so each frame's chain runs through all four stages
///   and every hop is measured every frame;
/// - lockstep: the controller publishes fresh commands only, on controller frames, and the
///   actuator waits for a command on those frames only. The frames between depend on nothing
///   newer than the last command, so the actuator steps them at once and the plant finds
///   their positions already queued.
///
/// An external controller answers controller frames only, in both modes, so with one the
/// real-time chain runs like lockstep's between controller frames. A remote one (on another
/// host, over the link) also receives the measurements of controller frames only: the
/// others would cross the network for nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schedule {
    /// Base frames per controller period.
    pub decimation: u64,
    /// Frames in the run.
    pub frames: u64,
    /// Lockstep or real time.
    pub mode: Mode,
    /// Base period on the wall clock [ns]: the simulated period over `pipeline.speed`
    /// (the same in lockstep, where nobody waits for the clock).
    pub period_ns: u64,
    /// Time from the plant's publish of x(t_k) to the deadline of frame k's positions [ns]:
    /// the period minus the plant's own integration budget.
    pub deadline_budget_ns: u64,
    /// Who fills the controller slot.
    pub controller: ControllerSlot,
    /// `pipeline.batch_wakeups`: see [`Schedule::batches_wakeups`].
    pub batch_wakeups: bool,
}

impl Schedule {
    /// The schedule of `scenario` in its `pipeline.mode`.
    pub fn of(scenario: &Scenario) -> Self {
        // Paced real time: the wall-clock frame is the simulated one over the speed.
        let period_s = scenario.base_period_s() / scenario.pipeline.speed;
        Self {
            decimation: scenario.decimation().max(1),
            frames: scenario.frames(),
            mode: scenario.pipeline.mode,
            period_ns: (period_s * 1e9).round() as u64,
            deadline_budget_ns: ((period_s * 1e9) - scenario.pipeline.plant_budget_us * 1e3)
                .max(0.0) as u64,
            controller: scenario.pipeline.controller,
            batch_wakeups: scenario.pipeline.batch_wakeups,
        }
    }

    /// Whether the controller steps on frame `k`.
    pub fn is_controller_frame(&self, k: u64) -> bool {
        k.is_multiple_of(self.decimation)
    }

    /// Frames between two samples on the command topic: 1 in real time with the built-in
    /// controller, the decimation otherwise.
    pub fn command_step(&self) -> u64 {
        match (self.mode, self.controller) {
            (Mode::Realtime, ControllerSlot::Builtin) => 1,
            _ => self.decimation,
        }
    }

    /// The frame whose command sample is in force during frame `k`.
    pub fn command_frame(&self, k: u64) -> u64 {
        k - k % self.command_step()
    }

    /// Whether `stage` steps its model on frame `k`.
    pub fn runs(&self, stage: Process, k: u64) -> bool {
        match stage {
            Process::Controller => self.is_controller_frame(k),
            _ => true,
        }
    }

    /// Whether `stage` waits for an input sample of frame `k` (the others use the input in
    /// force). Past the last frame a stage waits for the FINAL marker only.
    pub fn consumes(&self, stage: Process, k: u64) -> bool {
        match stage {
            Process::Actuator => k.is_multiple_of(self.command_step()) || k >= self.frames,
            Process::Controller if self.controller == ControllerSlot::Remote => {
                self.is_controller_frame(k) || k >= self.frames
            }
            _ => true,
        }
    }

    /// Whether frame `k`'s measurement goes to the controller (every frame, except to a
    /// remote controller: controller frames only).
    pub fn measurement_to_controller(&self, k: u64) -> bool {
        self.consumes(Process::Controller, k)
    }

    /// Whether a stage wakes its subscribers once per batch (just before it sleeps on its
    /// own input) instead of once per sample: in lockstep, where nobody downstream waits
    /// on a frame that the stage will not wait after (the plant publishes ten states while
    /// the positions are queued; the sensor is woken when the plant stops for the
    /// controller frame's chain). In real time every sample wakes its receiver, so that
    /// every hop is measured every frame.
    pub fn batches_wakeups(&self) -> bool {
        self.mode == Mode::Lockstep && self.batch_wakeups
    }

    /// Whether `stage` may rehearse its next step after frame `k`: in real time, when it
    /// woke for `k` (a frame's time before `k + 1`), its model does not run on `k` and runs
    /// on `k + 1`. In lockstep nothing waits on a warm step.
    pub fn rehearses(&self, stage: Process, k: u64) -> bool {
        self.mode == Mode::Realtime
            && self.consumes(stage, k)
            && !self.runs(stage, k)
            && self.runs(stage, k + 1)
    }

    /// Whether `stage` publishes a sample for frame `k`.
    pub fn publishes(&self, stage: Process, k: u64) -> bool {
        match stage {
            Process::Controller => k.is_multiple_of(self.command_step()),
            _ => true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schedule(mode: Mode) -> Schedule {
        let mut s = scenario::builtin("case1").unwrap();
        s.pipeline.mode = mode;
        Schedule::of(&s)
    }

    /// `pipeline.speed`: the wall-clock frame and its deadline scale, the plant's budget
    /// does not.
    #[test]
    fn a_paced_run_stretches_the_wall_clock_frame_and_its_deadline() {
        let mut s = scenario::builtin("case1").unwrap();
        s.pipeline.mode = Mode::Realtime;
        s.pipeline.speed = 0.2;
        let paced = Schedule::of(&s);
        assert_eq!(paced.period_ns, 5_000_000);
        assert_eq!(paced.deadline_budget_ns, 4_900_000);
        assert_eq!(paced.frames, 15_000);
    }

    #[test]
    fn the_controller_runs_every_tenth_frame_and_publishes_per_mode() {
        let rt = schedule(Mode::Realtime);
        let ls = schedule(Mode::Lockstep);
        assert_eq!((rt.decimation, rt.frames), (10, 15_000));
        assert_eq!(rt.deadline_budget_ns, 900_000);
        for k in 0..30 {
            let fresh = k % 10 == 0;
            for s in [rt, ls] {
                assert_eq!(s.runs(Process::Controller, k), fresh);
                assert!(s.runs(Process::Actuator, k) && s.runs(Process::Sensor, k));
                assert!(s.consumes(Process::Controller, k));
            }
            assert!(rt.publishes(Process::Controller, k));
            assert!(rt.consumes(Process::Actuator, k));
            // The frame before a controller frame, in real time only.
            assert_eq!(rt.rehearses(Process::Controller, k), k % 10 == 9);
            assert!(!ls.rehearses(Process::Controller, k));
            assert!(!rt.rehearses(Process::Plant, k) && !rt.rehearses(Process::Actuator, k));
            assert_eq!(rt.command_frame(k), k);
            assert_eq!(ls.publishes(Process::Controller, k), fresh);
            assert_eq!(ls.consumes(Process::Actuator, k), fresh);
            assert_eq!(ls.command_frame(k), k - k % 10);
        }
        // Past the end only the FINAL marker is left to wait for.
        assert!(ls.consumes(Process::Actuator, 15_001));
        // An external controller answers controller frames only, in real time too.
        let ext = Schedule {
            controller: ControllerSlot::External,
            ..rt
        };
        assert_eq!(ext.command_step(), 10);
        assert!(ext.consumes(Process::Actuator, 20) && !ext.consumes(Process::Actuator, 21));
        assert!(ext.consumes(Process::Controller, 21));
        assert!(ext.rehearses(Process::Controller, 29));
        // A remote one gets the measurements of controller frames only.
        let remote = Schedule {
            controller: ControllerSlot::Remote,
            ..ls
        };
        assert_eq!(remote.command_step(), 10);
        assert!(remote.consumes(Process::Controller, 20));
        assert!(!remote.consumes(Process::Controller, 21));
        let remote_rt = Schedule {
            mode: Mode::Realtime,
            ..remote
        };
        assert!(
            !remote_rt.rehearses(Process::Controller, 29),
            "it never woke for 29"
        );
        assert!(
            remote.consumes(Process::Controller, 15_000),
            "the FINAL marker"
        );
    }
}
