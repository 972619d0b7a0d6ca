//! One controller step at 25, 100, 400 and 1000 hidden units per network, on a measured
//! state taken from case1's trim with rates (networks on and updating every step), against
//! the same law with the networks off, measured in the same run. Then the 100-unit step
//! as the real-time chain calls it: once per frame after the thread slept, spun or had its
//! caches overwritten, or slept with a rehearsal of the step a millisecond before it (the
//! controller process's `rehearse_controller`, which also reads the networks' instruments
//! ahead), against the same step back to back.

use controller_proc::{Controller, Rehearsal};
use std::cell::RefCell;
use std::hint::black_box;
use std::io::Write as _;
use std::time::{Duration, Instant};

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

fn spin(d: Duration) {
    let t = Instant::now();
    while t.elapsed() < d {
        std::hint::spin_loop();
    }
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

    let (mut c, y) = controller(100, scenario::NnMode::On);
    after_idle(&mut c, &y, "the kernel's idle states");
    // What the real-time processes do with `cpu_idle = "poll"` (runtime::sched, which this
    // model crate does not link): a 0 us request, held while the file is open.
    let held = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .and_then(|mut f| f.write_all(&0i32.to_ne_bytes()).map(|()| f));
    match held {
        Ok(_f) => after_idle(&mut c, &y, "cores polling (cpu_dma_latency 0)"),
        Err(e) => println!("\n(no rows with the cores kept polling: /dev/cpu_dma_latency: {e})"),
    }
}

/// The step once per call after a sleep, a spin or a cache flush, against back to back.
fn after_idle(c: &mut Controller, y: &[f64; 13], idle: &str) {
    let warm = benchkit::time_each(2000, || {}, || c.step(black_box(y)));
    println!();
    benchkit::header(
        &format!("100-neuron step, one call after; {idle}"),
        "back to back",
    );
    benchkit::row("nothing (back to back)", &warm, &warm);
    let ahead = RefCell::new(c.clone());
    let t = benchkit::time_each(
        2000,
        || ahead.borrow_mut().prepare(),
        || ahead.borrow_mut().step(black_box(y)),
    );
    benchkit::row("back to back, instruments read ahead", &t, &warm);
    let ms = Duration::from_millis(1);
    let t = benchkit::time_each(2000, || std::thread::sleep(ms), || c.step(black_box(y)));
    benchkit::row("a 1 ms sleep", &t, &warm);
    let t = benchkit::time_each(300, || std::thread::sleep(10 * ms), || c.step(black_box(y)));
    benchkit::row("a 10 ms sleep", &t, &warm);
    // What the controller process does (`pipeline.realtime.rehearse_controller`): the frame
    // before, a spare copy repeats the last step and takes the law's place, and the new live
    // law reads its instruments ahead (`Controller::prepare`); then the same without the
    // read-ahead, the step reading them itself.
    for (read_ahead, name) in [
        (true, "10 ms, rehearsed 1 ms before"),
        (false, "10 ms, rehearsed, instruments in the step"),
    ] {
        let warmed = RefCell::new((Box::new(c.clone()), None::<Rehearsal>));
        let t = benchkit::time_each(
            300,
            || {
                std::thread::sleep(9 * ms);
                let (live, r) = &mut *warmed.borrow_mut();
                r.get_or_insert_with(|| Rehearsal::new(live)).rehearse(live);
                if read_ahead {
                    live.prepare();
                }
                std::thread::sleep(ms);
            },
            || {
                let (live, r) = &mut *warmed.borrow_mut();
                let out = live.step(black_box(y));
                if let Some(r) = r {
                    r.stepped(y);
                }
                out
            },
        );
        benchkit::row(name, &t, &warm);
    }
    let t = benchkit::time_each(2000, || spin(ms), || c.step(black_box(y)));
    benchkit::row("1 ms spinning", &t, &warm);
    let mut junk = vec![0u8; 8 << 20];
    let t = benchkit::time_each(
        500,
        || {
            for (i, b) in junk.iter_mut().enumerate().step_by(64) {
                *b = b.wrapping_add(i as u8);
            }
            black_box(&junk);
        },
        || c.step(black_box(y)),
    );
    benchkit::row("8 MiB written (caches cold)", &t, &warm);
}
