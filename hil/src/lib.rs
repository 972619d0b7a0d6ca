//! The `hil` launcher as a library, so integration tests and benchmarks can call it
//! without a shell.
//!
//! - [`args`]: the command line (types only); [`dispatch`] runs it; [`cmd`]: one module per
//!   command; [`error`]: how a command fails.
//! - [`prepare`]: scenario resolution and the run directory; [`summary`]: `summary.json`,
//!   with [`accounting`] (every measurement's expected, measured and missing samples);
//!   [`table`]: what is printed.
//! - [`sim`]: the in-process chain (`hil sim`); [`sim_feed`]: feeding it to the recorder.
//! - [`launcher`]: the process set (`hil run`), with [`children`] (starting and stopping
//!   them), [`status_line`] and [`recording`]: the `launcher` crate's, re-exported here
//!   under the names the commands use.
#![warn(missing_docs)]

/// `summary.json`'s accounting (the `rundir` crate's).
pub use ::rundir::accounting;
pub mod args;
pub mod cmd;
pub mod dispatch;
pub mod doctor;
pub mod error;
pub use ::launcher::launch as launcher;
pub use ::launcher::result as run_result;
pub use ::launcher::{attach, children, recording, sim_feed, status_line};
pub mod numfmt;
/// `hil plot`'s figures (the `figures` crate's).
pub use ::figures as plotting;
pub mod prepare;
pub mod run_summary;
/// `summary.json` (the `rundir` crate's).
pub use ::rundir::summary;
/// The in-process reference simulation (its own crate, shared with campaigns).
pub use ::sim;
pub mod table;
pub mod version;
