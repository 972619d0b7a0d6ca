//! One controller step at 25, 100, 400 and 1000 hidden units per network, on a measured
//! state taken mid-manoeuvre of case1 (networks on, both updating every step).

use controller_proc::Controller;
use std::hint::black_box;

fn main() {
    divan::main();
}

#[divan::bench(args = [25, 100, 400, 1000])]
fn step(b: divan::Bencher, neurons: usize) {
    let mut s = scenario::builtin("case1").expect("case1");
    s.controller.nn1.neurons = neurons;
    s.controller.nn2.neurons = neurons;
    let trim = s.trim().expect("trim");
    let mut c = Controller::with_trim(&s, &trim);
    let mut y = trim.state;
    y[f16_model::idx::Q_RAD_S] = 0.05;
    y[f16_model::idx::P_RAD_S] = 0.2;
    // Warm up past the first step so both networks update on every measured call.
    c.step(&y);
    b.bench_local(|| c.step(black_box(&y)));
}

/// The same step with the networks off: the nominal backstepping law alone, the baseline
/// the network cost is measured against.
#[divan::bench]
fn step_nn_off(b: divan::Bencher) {
    let mut s = scenario::builtin("case1").expect("case1");
    s.controller.nn = scenario::NnMode::Off;
    let trim = s.trim().expect("trim");
    let mut c = Controller::with_trim(&s, &trim);
    let mut y = trim.state;
    y[f16_model::idx::Q_RAD_S] = 0.05;
    c.step(&y);
    b.bench_local(|| c.step(black_box(&y)));
}
