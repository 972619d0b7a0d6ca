//! Flight figures of a run, one implementation for every place that computes them: `hil
//! sim` feeds frames from its chain, the launcher and the recorder the frames the monitor
//! rebuilt from the topics. One [`frame::FrameRecord`] per base frame goes in; tracking,
//! surface use, AME, network norms and the trajectory digest come out (`trajectory.csv`
//! is the `rundir` crate's).
//! Plain library, no IPC.
#![warn(missing_docs)]

pub mod flight;
pub mod metrics;
pub mod oscillation;
