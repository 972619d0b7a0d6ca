//! `hil sim` cost: the frame loop alone, and with `trajectory.csv` written, for case1.
//! Prints medians over repeated runs and the real-time factor.

use benchkit::median;
use std::time::Instant;

fn main() {
    let s = scenario::builtin("case1").expect("case1");
    let runs = 15;
    let mut bare = Vec::new();
    let mut csv = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        hil::sim::simulate(&s, |_| Ok(())).expect("sim");
        bare.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        hil::sim::simulate_to_csv(&s, std::io::sink()).expect("sim");
        csv.push(t.elapsed().as_secs_f64());
    }
    let (b, c) = (median(&mut bare), median(&mut csv));
    println!(
        "hil sim case1 ({} s simulated), median of {runs} runs:",
        s.duration_s
    );
    println!(
        "  frame loop only        {:8.1} ms  {:6.0}x real time",
        b * 1e3,
        s.duration_s / b
    );
    println!(
        "  with trajectory.csv    {:8.1} ms  {:6.0}x real time  ({:.2}x the loop alone)",
        c * 1e3,
        s.duration_s / c,
        c / b
    );
}
