//! A run directory's files, each with one schema that its writer and every reader share,
//! so a column or field renamed on one side cannot go unnoticed on the other.
//!
//! - [`bench`]: `bench.json` of `hil bench realtime`, its rows and histograms;
//! - [`summary`]: `summary.json` of `hil sim` and `hil run`, with [`accounting`] (every
//!   measurement's expected, measured and missing samples);
//! - [`attach`]: `attach.json`, for an external controller;
//! - [`controller_log`]: `controller.csv`, every step the controller computed, late or not;
//! - [`deadline`]: a run's deadline misses and their causes;
//! - [`id`]: [`id::RunId`], the run's name in files, argv and samples;
//! - [`process`]: `proc/<name>.json`, each process's report;
//! - [`run`]: how a run and its processes ended, and on what machine (`summary.json`,
//!   `proc/<name>.json`);
//! - [`trajectory`]: `trajectory.csv`, one row per base frame: its [`trajectory::Column`]s,
//!   the writers (in line and on a thread of their own) and the reader.
#![warn(missing_docs)]

pub mod accounting;
pub mod attach;
pub mod bench;
pub mod controller_log;
pub mod deadline;
pub mod id;
pub mod process;
pub mod run;
pub mod summary;
pub mod trajectory;

pub use id::RunId;
pub use trajectory::{Column, Trajectory, TrajectoryError};
