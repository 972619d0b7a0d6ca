//! What the unit tests of several modules feed the law.

use f16_model::{StateVector, Trim, idx};

/// A measured state that moves: the trim with rates and angles on slow sinusoids (step k
/// of a 100 Hz controller).
pub(crate) fn measured(trim: &Trim, k: u64) -> StateVector {
    let t = k as f64 * 0.01;
    let mut y = trim.state;
    y[idx::P_RAD_S] += 0.2 * (1.3 * t).sin();
    y[idx::Q_RAD_S] += 0.05 * (0.7 * t).sin();
    y[idx::R_RAD_S] += 0.02 * (2.1 * t).cos();
    y[idx::ALPHA_RAD] += 0.02 * (0.5 * t).sin();
    y[idx::PHI_RAD] += 0.3 * (0.4 * t).sin();
    y
}
