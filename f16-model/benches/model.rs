//! One derivative evaluation and one RK4 step of the F-16 model, with the RK4 step's ratio
//! to the derivative (the baseline) measured in the same run.

use f16_model::{AeroAdjust, F16, ModelOptions, TrimSpec, trim};
use std::hint::black_box;

fn main() {
    let m = F16::new(ModelOptions::default());
    let t = trim(
        &m,
        &TrimSpec {
            vt_ft_s: 600.0,
            altitude_ft: 10_000.0,
            turn_rate_rad_s: 0.0,
        },
    )
    .expect("trim");
    let (x, u) = (t.state, t.control);
    let adj = AeroAdjust::TRUE_AIRCRAFT;
    let deriv = benchkit::time(200, || {
        m.derivatives(black_box(&x), black_box(&u), black_box(&adj))
    });
    let rk4 = benchkit::time(200, || {
        m.rk4_step(black_box(&x), black_box(&u), black_box(&adj), 1e-3)
    });
    benchkit::header("F-16 model (600 ft/s, 10 000 ft trim)", "derivative");
    benchkit::row("derivatives (13 states)", &deriv, &deriv);
    benchkit::row("rk4_step (1 ms)", &rk4, &deriv);
}
