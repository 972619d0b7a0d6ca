//! The Stevens & Lewis F-16 six-degree-of-freedom model (*Aircraft Control and Simulation*,
//! Appendix A), as a plain library: embedded tables, the 13-state derivative function, RK4
//! and trim. No I/O, no allocation: usable from a real-time loop, a test or a benchmark.
//!
//! Units are the model's own (ft, s, slug, lbf; angles in the state in rad, table inputs and
//! surface deflections in deg). The tables in `data/` are copies of the project's reference
//! data with their provenance headers; `build.rs` turns them into constants.
//!
//! ```
//! use f16_model::{AeroAdjust, Control, F16, ModelOptions, TrimSpec, trim};
//! let model = F16::new(ModelOptions::default());
//! let t = trim(&model, &TrimSpec { vt_ft_s: 502.0, altitude_ft: 0.0, turn_rate_rad_s: 0.0 }).unwrap();
//! let next = model.rk4_step(&t.state, &t.control, &AeroAdjust::TRUE_AIRCRAFT, 1e-3);
//! assert!((next[0] - 502.0).abs() < 1e-6);
//! ```
#![warn(missing_docs)]

pub mod engine;
pub mod model;
pub mod tables;
pub mod trim;

pub use model::{
    AeroAdjust, AeroCoefficients, CONTROL_LIMITS, CONTROL_NAMES, CONTROL_SIGNS, Control,
    ControlLimits, F16, InertiaForm, ModelOptions, N_STATES, Outputs, STATE_NAMES, StateVector,
    idx,
};
pub use trim::{LimitHit, RESIDUAL_NAMES, TRIM_TOLERANCE, Trim, TrimError, TrimSpec, trim};

/// Degrees per radian, the constant the original code uses (57.29578, not 180/pi).
pub const RAD_TO_DEG: f64 = tables::RAD_TO_DEG;
