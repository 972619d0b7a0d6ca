//! Running the process set of `pipeline.md`: what `hil run` and `hil controller` do between
//! a resolved scenario and a [`result::RunResult`], and how `hil sim` hands its frames to
//! the recorder.
//!
//! - [`children`]: finding the process binaries, starting each with its
//!   [`runtime::ProcessArgs`], noticing how it ended, stopping them in order;
//! - [`launch`]: one run of the set: the domain, the children, the supervision, the result;
//! - `watch`: the launcher's own monitor of the run and its supervision loop (connect,
//!   START, watchdog and stall attribution, the end);
//! - [`result`]: what a run produced, and why one could not start;
//! - [`recording`]: where a run is recorded and what the recorder reported;
//! - [`attach`]: `attach.json`, for an external controller;
//! - [`sim_feed`]: `hil sim`'s frames to the recorder;
//! - [`status_line`]: the live line on the terminal.
#![warn(missing_docs)]

pub mod attach;
pub mod children;
pub mod launch;
pub mod recording;
pub mod replay_feed;
pub mod result;
pub mod sim_feed;
pub mod status_line;
mod watch;
