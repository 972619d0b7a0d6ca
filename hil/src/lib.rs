//! The `hil` launcher as a library, so integration tests and benchmarks can call it
//! without a shell.
//!
//! - [`args`]: the command line (types only); [`dispatch`] runs it; [`cmd`]: one module per
//!   command; [`error`]: how a command fails.
//! - [`rundir`]: scenario resolution and the run directory; [`summary`]: `summary.json`,
//!   with [`accounting`] (every measurement's expected, measured and missing samples);
//!   [`table`]: what is printed.
//! - [`sim`]: the in-process chain (`hil sim`); [`sim_feed`]: feeding it to the recorder.
//! - [`launcher`]: the process set (`hil run`), with [`children`] (starting and stopping
//!   them), the watch loop, [`status_line`] and [`recording`].
#![warn(missing_docs)]

pub mod accounting;
pub mod args;
pub mod attach;
pub mod children;
pub mod cmd;
pub mod dispatch;
pub mod doctor;
pub mod error;
pub mod launcher;
pub mod numfmt;
pub mod plotting;
pub mod recording;
pub mod run_result;
pub mod rundir;
/// The in-process reference simulation (its own crate, shared with campaigns).
pub use ::sim;
pub mod sim_feed;
pub mod status_line;
pub mod summary;
pub mod table;
pub mod version;
mod watch;
