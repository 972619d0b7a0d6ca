//! A run directory's files, each with one schema that its writer and every reader share,
//! so a column or field renamed on one side cannot go unnoticed on the other.
//!
//! - [`trajectory`]: `trajectory.csv`, one row per base frame: its [`trajectory::Column`]s,
//!   the writers (in line and on a thread of their own) and the reader.
#![warn(missing_docs)]

pub mod trajectory;

pub use trajectory::{Column, Trajectory, TrajectoryError};
