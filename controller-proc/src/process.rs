//! The controller in the process set: on controller frames (k mod decimation = 0) step the
//! law and publish the fresh command; between them the command in force, where the
//! [`frame::Schedule`] says the topic carries it (every frame in real time, so each frame's
//! chain runs through all four stages and every hop is measured every frame).

use crate::{ControlOutput, Controller};
use f16_model::StateVector;
use ipc::{Command, Measurement, flags};
use latency::id;
use runtime::drive::{Shell, drive};
use runtime::report::ControllerReport;
use runtime::{Ctx, Outcome, Process, ProcessError, StageReport};

struct ControllerShell {
    law: Controller,
    counts: ControllerReport,
    scenario: scenario::Scenario,
}

impl Shell for ControllerShell {
    type Model = Controller;
    type In = Measurement;
    type Out = Command;
    const PROCESS: Process = Process::Controller;
    const INPUT: &'static str = "measurement";
    const HOP_IN: u32 = id::HOP_SENSOR_CONTROLLER;
    const COMPUTE: u32 = id::COMPUTE_CONTROLLER;

    fn model(&mut self) -> &mut Controller {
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
    fn at_end(&mut self) -> Result<(), ProcessError> {
        self.law
            .save(&self.scenario)
            .map_err(|e| ProcessError::Model(format!("saving the weights: {e}")))
    }
}

/// A controller FMU in the law's place (`controller.law = "fmu"`): the same loop, timing
/// and samples; a failed FMI call ends the process naming the call and its status.
struct FmuShell {
    fmu: fmu_host::FmuController,
    counts: ControllerReport,
}

impl Shell for FmuShell {
    type Model = fmu_host::FmuController;
    type In = Measurement;
    type Out = Command;
    const PROCESS: Process = Process::Controller;
    const INPUT: &'static str = "measurement";
    const HOP_IN: u32 = id::HOP_SENSOR_CONTROLLER;
    const COMPUTE: u32 = id::COMPUTE_CONTROLLER;

    fn model(&mut self) -> &mut fmu_host::FmuController {
        &mut self.fmu
    }
    fn decode(&self, m: &Measurement) -> StateVector {
        m.measured
    }
    fn encode(&mut self, o: &ControlOutput) -> Command {
        self.counts.controller_steps += 1;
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
        ControllerShell::set_timing(c, hop_ns, compute_ns, rejected)
    }
    fn report(&self) -> StageReport {
        StageReport::Controller(self.counts)
    }
}

/// Load the scenario's controller FMU (before the loop: unpacking, loading and
/// initializing it is start-up work).
fn load_fmu(
    scenario: &scenario::Scenario,
    trim: &f16_model::Trim,
) -> Result<fmu_host::FmuController, ProcessError> {
    let f = scenario.controller.fmu.as_ref().ok_or_else(|| {
        ProcessError::Config("controller.law = \"fmu\" without controller.fmu.path".into())
    })?;
    let mapping = match &f.mapping {
        Some(m) => fmu_host::Mapping::load(m).map_err(|e| ProcessError::Config(e.to_string()))?,
        None => fmu_host::Mapping::default(),
    };
    fmu_host::FmuController::load(&f.path, &mapping, scenario, trim)
        .map_err(|e| ProcessError::Config(e.to_string()))
}

/// Run until the sensor's FINAL marker, then wait for the launcher's STOP.
pub fn run(ctx: &mut Ctx) -> Result<Outcome, ProcessError> {
    let trim = ctx
        .scenario
        .trim()
        .map_err(|e| ProcessError::Model(format!("initial trim: {e}")))?;
    if ctx.scenario.controller.law == scenario::Law::Fmu {
        let fmu = load_fmu(&ctx.scenario, &trim)?;
        let last = Command {
            command: trim.control.as_array(),
            ..Command::default()
        };
        let shell = FmuShell {
            fmu,
            counts: ControllerReport::default(),
        };
        return drive(ctx, shell, [0.0; f16_model::N_STATES], last);
    }
    let law = Controller::load(&ctx.scenario, &trim)
        .map_err(|e| ProcessError::Config(format!("loading the weights: {e}")))?;
    let last = Command {
        command: trim.control.as_array(),
        ..Command::default()
    };
    let shell = ControllerShell {
        law,
        counts: ControllerReport::default(),
        scenario: ctx.scenario.clone(),
    };
    drive(ctx, shell, [0.0; f16_model::N_STATES], last)
}
