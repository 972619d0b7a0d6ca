//! Flight figures of a run, one implementation for every place that computes them: `hil
//! sim` feeds frames from its loop, the launcher and the recorder rebuild the same frames
//! from the topics ([`assemble::Assembler`]). One [`metrics::FrameRecord`] per base frame
//! goes in; tracking, surface use, AME, network norms, the trajectory digest and
//! `trajectory.csv` come out.
#![warn(missing_docs)]

pub mod assemble;
pub mod metrics;
