//! One controller step at 25, 100, 400 and 1000 hidden units per network, on a measured
//! state taken from case1's trim with rates (networks on and updating every step), against
//! the same law with the networks off, measured in the same run.

use controller_proc::Controller;
use std::hint::black_box;

fn controller(neurons: usize, nn: scenario::NnMode) -> (Controller, [f64; 13]) {
    let mut s = scenario::builtin("case1").expect("case1");
    s.controller.nn = nn;
    s.controller.nn1.neurons = neurons;
    s.controller.nn2.neurons = neurons;
    let trim = s.trim().expect("trim");
    let mut c = Controller::with_trim(&s, &trim);
    let mut y = trim.state;
    y[f16_model::idx::Q_RAD_S] = 0.05;
    y[f16_model::idx::P_RAD_S] = 0.2;
    // Past the first step, so both networks update on every measured call.
    c.step(&y);
    (c, y)
}

fn main() {
    let (mut off, y) = controller(100, scenario::NnMode::Off);
    let base = benchkit::time(200, || off.step(black_box(&y)));
    benchkit::header("controller step", "nn off");
    benchkit::row("nn off (nominal backstepping)", &base, &base);
    for n in [25, 100, 400, 1000] {
        let (mut c, y) = controller(n, scenario::NnMode::On);
        let t = benchkit::time(200, || c.step(black_box(&y)));
        benchkit::row(&format!("nn on, {n} neurons"), &t, &base);
    }
}
