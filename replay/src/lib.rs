//! Regression testing a controller: "what did my change do?"
//!
//! - [`open_loop`]: `hil replay`: a run's recorded measurements into a controller of the
//!   run's scenario, frame by frame; its commands against the recorded ones. The plant
//!   does not fly, so a difference is the controller's alone, found at its first frame.
//! - [`closed_loop`]: `hil diff`: two runs, every `trajectory.csv` signal frame by frame and
//!   the summaries' flight figures side by side.
//! - [`compare`]: one signal of two runs: largest differences, the first sample over its
//!   tolerance.
//!
//! Both read run directories through `rundir`'s schemas; neither knows IPC.
#![warn(missing_docs)]

pub mod closed_loop;
pub mod compare;
pub mod open_loop;

pub use compare::{Pair, SignalDiff, ToleranceError, Tolerances, first_divergence};
