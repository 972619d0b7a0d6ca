//! The `hil` launcher as a library: argument types, model tools and (later) the simulation
//! and run commands, so integration tests and benchmarks can call them without a shell.
#![warn(missing_docs)]

pub mod bench_cmd;
pub mod cli;
pub use report::metrics;
pub mod latency;
pub mod launcher;
pub mod model_cmd;
pub mod numfmt;
pub mod run_cmd;
pub mod sim;
pub mod sim_cmd;
pub mod sim_record;
pub mod transport_bench;

/// Pin the calling thread to `core`; false if the core is not available to it.
pub fn pin_to_core(core: usize) -> bool {
    runtime::sched::pin(core)
}
