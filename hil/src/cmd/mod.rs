//! The commands, one module each; each takes its arguments from [`crate::args`].

pub mod bench;
pub mod controller;
pub mod doctor;
pub mod fmu;
pub mod margins;
pub mod model;
pub mod plot;
pub mod replay;
pub mod ring;
pub mod rtbench;
pub mod run;
pub mod sim;
pub mod sweep;
pub mod transport;
pub mod wire;
