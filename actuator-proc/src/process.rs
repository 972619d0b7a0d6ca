//! The actuators in the process set: publish each frame's surface positions from the
//! command in force (see [`frame::Schedule`] for which frames wait for a command).

use crate::Actuator;
use f16_model::Control;
use ipc::{Command, Surfaces, flags};
use latency::id;
use runtime::drive::{Shell, drive};
use runtime::report::ActuatorReport;
use runtime::{Ctx, Outcome, Process, ProcessError, StageReport};

struct ActuatorShell(Actuator);

impl Shell for ActuatorShell {
    type Model = Actuator;
    type In = Command;
    type Out = Surfaces;
    const PROCESS: Process = Process::Actuator;
    const INPUT: &'static str = "command";
    const HOP_IN: u32 = id::HOP_CONTROLLER_ACTUATOR;
    const COMPUTE: u32 = id::COMPUTE_ACTUATOR;

    fn model(&mut self) -> &mut Actuator {
        &mut self.0
    }
    fn decode(&self, c: &Command) -> Control {
        Control::from_array(c.command)
    }
    fn encode(&mut self, positions: &Control) -> Surfaces {
        Surfaces {
            positions: positions.as_array(),
            ..Surfaces::default()
        }
    }
    fn in_force(&self, last: &Surfaces) -> Surfaces {
        *last
    }
    fn final_marker(&self, _received: &Command, _last: &Surfaces) -> Surfaces {
        Surfaces {
            flags: flags::FINAL,
            ..Surfaces::default()
        }
    }
    fn set_timing(s: &mut Surfaces, hop_ns: Option<u64>, compute_ns: u64, rejected: u32) {
        s.hop_in_ns = hop_ns.unwrap_or(0);
        s.compute_ns = compute_ns;
        if hop_ns.is_some() {
            s.flags |= flags::COMMAND_RECEIVED;
        }
        s.rejected = rejected;
    }
    fn report(&self) -> StageReport {
        StageReport::Actuator(ActuatorReport {
            delay_frames: self.0.delay_frames() as u64,
        })
    }
}

/// Run until the controller's FINAL marker, then wait for the launcher's STOP.
pub fn run(ctx: &mut Ctx) -> Result<Outcome, ProcessError> {
    let trim = ctx
        .scenario
        .trim()
        .map_err(|e| ProcessError::Model(format!("initial trim: {e}")))?;
    let actuator = Actuator::new(&ctx.scenario, &trim.control);
    drive(
        ctx,
        ActuatorShell(actuator),
        trim.control,
        Surfaces::default(),
    )
}
