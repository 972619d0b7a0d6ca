//! One derivative evaluation and one RK4 step of the F-16 model.

use f16_model::{AeroAdjust, Control, F16, ModelOptions, TrimSpec, trim};
use std::hint::black_box;

fn main() {
    divan::main();
}

fn setup() -> (F16, [f64; 13], Control) {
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
    (m, t.state, t.control)
}

#[divan::bench]
fn derivatives(b: divan::Bencher) {
    let (m, x, u) = setup();
    b.bench(|| {
        m.derivatives(
            black_box(&x),
            black_box(&u),
            black_box(&AeroAdjust::TRUE_AIRCRAFT),
        )
    });
}

#[divan::bench]
fn rk4_step(b: divan::Bencher) {
    let (m, x, u) = setup();
    b.bench(|| {
        m.rk4_step(
            black_box(&x),
            black_box(&u),
            black_box(&AeroAdjust::TRUE_AIRCRAFT),
            1e-3,
        )
    });
}
