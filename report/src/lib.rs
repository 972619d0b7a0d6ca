//! Flight figures of a run, one implementation for every place that computes them: `hil
//! sim` feeds frames from its chain, the launcher and the recorder the frames the monitor
//! rebuilt from the topics. One [`frame::FrameRecord`] per base frame goes in; tracking,
//! surface use, AME, network norms, the trajectory digest and `trajectory.csv` come out.
//! Plain library, no IPC.
#![warn(missing_docs)]

pub mod metrics;
pub mod oscillation;
