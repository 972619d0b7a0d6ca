//! Shin & Kim's discrete-time NN-augmented backstepping controller, as rebuilt in
//! `controller.md`: third-order command filters run two steps ahead, a nominal affine model
//! with modelling errors, two online-adapted sigmoid networks (slow and fast subsystem),
//! an optional coupling correction, saturation, and a conditioning check that holds the
//! last command instead of dividing by a near-singular matrix.
//!
//! Plain library, no IPC. Fixed-size nalgebra types for the 3-vectors and 3x3 matrices;
//! network weights are allocated once (their size is configuration) and updated in place,
//! so a step allocates nothing.
#![warn(missing_docs)]

#[cfg(feature = "process")]
pub mod process;

mod aware;
pub mod estimator;
/// The command filter lives in the `reference` crate (shared with the flight metrics).
pub use reference::filter;
pub mod law;
pub mod network;
pub mod rehearsal;
pub mod slot;
#[cfg(test)]
mod testing;
/// The nominal model (its own crate, shared with the flight metrics).
pub use ::nominal;
pub mod weights;

pub use law::{ControlOutput, Controller, ControllerError};
pub use nominal::NominalModel;
pub use rehearsal::Rehearsal;
pub use slot::{SlotController, SlotError};
