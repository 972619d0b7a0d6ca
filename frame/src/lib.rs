//! The frame of `pipeline.md`, written once. One base frame k covers [t_k, t_{k+1}):
//!
//! 1. the plant publishes the state x(t_k);
//! 2. the sensor measures it;
//! 3. on controller frames (k mod decimation = 0) the controller computes u(k);
//! 4. the actuator advances one frame with the command in force and gives the positions
//!    for frame k;
//! 5. the plant integrates to x(t_{k+1}) with those positions held over the frame.
//!
//! Every stage is a [`Stage`]: inputs in, one step, outputs out, no I/O. [`Chain`] runs the
//! four in that order in one process (`hil sim`, campaigns, benchmarks); the process set runs
//! each stage in its own process around the same [`Stage::step`], and [`Schedule`] says for
//! both which stage acts, waits and publishes on which frame. Plain library, no IPC.
#![warn(missing_docs)]

mod chain;
mod digest;
mod record;
mod schedule;

pub use chain::{Chain, FrameStep};
pub use digest::TrajectoryDigest;
pub use record::{ControlOutput, FrameRecord};
pub use scenario::{ControllerSlot, Mode, Process};
pub use schedule::Schedule;

/// One stage of the frame chain: a pure step from its input to its output for frame k.
///
/// A stage keeps its own state (the plant its x, the actuator its delay line) and never
/// blocks, sleeps or does I/O: the driver around it (the in-process [`Chain`], or a process
/// loop) decides when it runs and where its input comes from. Modelled on copper-rs's single
/// task trait.
pub trait Stage {
    /// What the stage consumes for one frame.
    type Input;
    /// What it produces.
    type Output;
    /// Why a step can fail (`std::convert::Infallible` for stages that cannot).
    type Error;
    /// Step frame `frame` with `input`.
    fn step(&mut self, frame: u64, input: &Self::Input) -> Result<Self::Output, Self::Error>;
}
