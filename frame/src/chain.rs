//! The frame chain in one process: the reference every process-set run must reproduce.

use crate::{ControlOutput, FrameRecord, Process, Schedule, Stage};
use f16_model::{Control, StateVector};
use std::convert::Infallible;

/// One frame the chain ran: its record, and whether the plant's integration to the next
/// frame succeeded (an error: it left its envelope, the chain stays at this frame).
pub type FrameStep<E> = (FrameRecord, Result<(), E>);

/// The four stages stepped in the order of `pipeline.md`, in one process, no IPC.
pub struct Chain<P, S, C, A> {
    /// The plant.
    pub plant: P,
    /// The sensor.
    pub sensor: S,
    /// The controller.
    pub controller: C,
    /// The actuators.
    pub actuator: A,
    schedule: Schedule,
    state: StateVector,
    command: Control,
    frame: u64,
}

impl<P, S, C, A> Chain<P, S, C, A>
where
    P: Stage<Input = Control, Output = StateVector>,
    S: Stage<Input = StateVector, Output = StateVector, Error = Infallible>,
    C: Stage<Input = StateVector, Output = ControlOutput>,
    A: Stage<Input = Control, Output = Control, Error = Infallible>,
{
    /// A chain at frame 0 with the plant in `x0` and `command` in force (the trim).
    pub fn new(
        plant: P,
        sensor: S,
        controller: C,
        actuator: A,
        schedule: Schedule,
        x0: StateVector,
        command: Control,
    ) -> Self {
        Self {
            plant,
            sensor,
            controller,
            actuator,
            schedule,
            state: x0,
            command,
            frame: 0,
        }
    }

    /// The next frame to run.
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// The state x(t_k) of the next frame.
    pub fn state(&self) -> &StateVector {
        &self.state
    }

    /// Run one frame. The record is complete whatever the plant's integration gave: on an
    /// error (the plant left its envelope) the record of the frame still stands and the
    /// chain does not advance. A controller that fails (a hosted FMU whose call returned
    /// an error) gives no command, so no record: its error, the chain where it was.
    pub fn step(&mut self) -> Result<FrameStep<P::Error>, C::Error> {
        let k = self.frame;
        // 1. the plant publishes x(t_k); 2. the sensor measures it.
        let x = self.state;
        let y = ok(self.sensor.step(k, &x));
        // 3. the controller on its frames.
        let out = if self.schedule.runs(Process::Controller, k) {
            Some(self.controller.step(k, &y)?)
        } else {
            None
        };
        if let Some(o) = &out {
            self.command = o.command;
        }
        // 4. the actuator advances one frame with the command in force.
        let surfaces = ok(self.actuator.step(k, &self.command));
        let record = FrameRecord {
            frame: k,
            state: x,
            command: self.command,
            surfaces,
            controller: out,
            measured: Some(y),
        };
        // 5. the plant integrates to t_{k+1}.
        let integrated = self.plant.step(k, &surfaces).map(|next| {
            self.state = next;
            self.frame += 1;
        });
        Ok((record, integrated))
    }
}

/// The value of a step that cannot fail.
fn ok<T>(r: Result<T, Infallible>) -> T {
    match r {
        Ok(v) => v,
        Err(never) => match never {},
    }
}
