//! The `hil` launcher as a library: argument types, model tools and (later) the simulation
//! and run commands, so integration tests and benchmarks can call them without a shell.
#![warn(missing_docs)]

pub mod cli;
pub mod metrics;
pub mod model_cmd;
pub mod numfmt;
pub mod sim;
pub mod sim_cmd;
