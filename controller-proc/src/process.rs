//! The controller in the process set: on controller frames (k mod decimation = 0) step the
//! law and publish the fresh command; between them the command in force, where the
//! [`frame::Schedule`] says the topic carries it (every frame in real time, so each frame's
//! chain runs through all four stages and every hop is measured every frame).

use crate::{ControlOutput, Rehearsal, SlotController, SlotError};
use f16_model::StateVector;
use ipc::{Command, Measurement, flags};
use latency::id;
use runtime::drive::{Shell, drive};
use runtime::report::ControllerReport;
use runtime::{Ctx, Outcome, Process, ProcessError, StageReport};

/// The law, or a controller FMU in its place (`controller.law = "fmu"`): the same loop,
/// timing and samples; a failed FMI call ends the process naming the call and its status.
struct ControllerShell {
    law: LiveLaw,
    counts: ControllerReport,
    scenario: scenario::Scenario,
}

/// The slot's controller and, for this crate's law in real time, its spare copy
/// (`pipeline.realtime.rehearse_controller`).
struct LiveLaw {
    slot: SlotController,
    rehearsal: Option<Rehearsal>,
}

impl frame::Stage for LiveLaw {
    type Input = StateVector;
    type Output = ControlOutput;
    type Error = fmu_host::StepError;
    fn step(&mut self, frame: u64, y: &StateVector) -> Result<ControlOutput, Self::Error> {
        let out = self.slot.step(frame, y)?;
        if let Some(r) = &mut self.rehearsal {
            r.stepped(y);
        }
        Ok(out)
    }
}

impl Shell for ControllerShell {
    type Model = LiveLaw;
    type In = Measurement;
    type Out = Command;
    const PROCESS: Process = Process::Controller;
    const INPUT: &'static str = "measurement";
    const HOP_IN: u32 = id::HOP_SENSOR_CONTROLLER;
    const COMPUTE: u32 = id::COMPUTE_CONTROLLER;

    fn model(&mut self) -> &mut LiveLaw {
        &mut self.law
    }
    fn decode(&self, m: &Measurement) -> StateVector {
        m.measured
    }
    fn encode(&mut self, o: &ControlOutput) -> Command {
        self.counts.controller_steps += 1;
        self.counts.held_steps += u64::from(o.held);
        Command::from(o)
    }
    fn in_force(&self, last: &Command) -> Command {
        last.in_force()
    }
    fn final_marker(&self, _received: &Measurement, last: &Command) -> Command {
        Command {
            flags: flags::FINAL,
            ..*last
        }
    }
    fn set_timing(c: &mut Command, hop_ns: Option<u64>, compute_ns: u64, rejected: u32) {
        c.hop_in_ns = hop_ns.unwrap_or(0);
        c.compute_ns = compute_ns;
        c.rejected = rejected;
    }
    fn report(&self) -> StageReport {
        StageReport::Controller(self.counts)
    }
    fn rehearse(&mut self) {
        if let SlotController::Law(live) = &mut self.law.slot {
            if let Some(r) = &mut self.law.rehearsal {
                r.rehearse(live);
            }
            // Rehearsed or not (the spare given up, rehearsal off): the instruments ahead.
            live.prepare();
        }
    }
    fn at_end(&mut self) -> Result<(), ProcessError> {
        if let Some(r) = &self.law.rehearsal {
            self.counts.rehearsals = r.rehearsals();
            self.counts.rehearsal_lost = r.lost();
        }
        self.law
            .slot
            .save(&self.scenario)
            .map_err(|e| ProcessError::Model(format!("saving the weights: {e}")))
    }
}

/// Run until the sensor's FINAL marker, then wait for the launcher's STOP.
pub fn run(ctx: &mut Ctx) -> Result<Outcome, ProcessError> {
    let trim = ctx
        .scenario
        .trim()
        .map_err(|e| ProcessError::Model(format!("initial trim: {e}")))?;
    let law = SlotController::load(&ctx.scenario, &trim).map_err(|e| {
        ProcessError::Config(match e {
            SlotError::Weights(e) => format!("loading the weights: {e}"),
            SlotError::Fmu(e) => e.to_string(),
        })
    })?;
    let last = Command {
        command: trim.control.as_array(),
        ..Command::default()
    };
    let rehearsal = match &law {
        SlotController::Law(live)
            if ctx.scenario.pipeline.mode == scenario::Mode::Realtime
                && ctx.scenario.pipeline.realtime.rehearse_controller =>
        {
            Some(Rehearsal::new(live))
        }
        _ => None,
    };
    let shell = ControllerShell {
        law: LiveLaw {
            slot: law,
            rehearsal,
        },
        counts: ControllerReport::default(),
        scenario: ctx.scenario.clone(),
    };
    drive(ctx, shell, [0.0; f16_model::N_STATES], last)
}
