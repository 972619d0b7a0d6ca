//! A linear controller in the loop of a hil run, in Rust: proportional-integral on alpha
//! with pitch-rate damping (elevator), the same on the bank angle with roll-rate damping
//! (aileron), a yaw damper with sideslip feedback (rudder), tracking the scenario's
//! reference as the run hands it over. The gains are the Python example's
//! (`examples/python/pd_controller.py`); it flies the same.
//!
//! ```text
//! hil run --scenario case1 --controller external &
//! cargo run --release -p hil-client --example pd_controller -- out/case1/lockstep [--place] [--core N] [--fifo PRIO]
//! ```
//!
//! `--place` runs it where and as the built-in controller would (real time: the chain's
//! core, its SCHED_FIFO priority, mlockall); `--core` and `--fifo` choose by hand.

use hil_client::{ALPHA, BETA, P, PHI, Q, R};
use std::process::ExitCode;

// Signs (docs/wire.md): + elevator pitches nose-down, + aileron rolls left, + rudder
// yaws nose-left.
const K_ALPHA: f64 = 4.0;
const K_Q: f64 = 2.0;
const K_PHI: f64 = 2.5;
const K_P: f64 = 0.6;
const K_BETA: f64 = 3.0;
const K_R: f64 = 1.0;
const KI_ALPHA: f64 = 8.0;
const KI_PHI: f64 = 0.3;

fn run(
    dir: &str,
    place: bool,
    core: Option<usize>,
    fifo: Option<i32>,
) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(c) = core {
        hil_client::pin_to_core(c)?;
    }
    if let Some(p) = fifo {
        hil_client::set_realtime_priority(p)?;
    }
    let s = hil_client::attach(dir, "pd-controller-rs")?;
    if place {
        s.place_like_builtin()?;
    }
    let trim = s.trim_control();
    let dt = s.controller_period_s();
    let mut integral = [0.0f64; 2];
    for m in s.measurements() {
        let m = m?;
        if m.is_final {
            break;
        }
        let y = &m.measured;
        let e_alpha = (y[ALPHA] - m.reference_rad[0]).to_degrees();
        let e_phi = (y[PHI] - m.reference_rad[2]).to_degrees();
        integral[0] += e_alpha * dt;
        integral[1] += e_phi * dt;
        let u = [
            trim[0],
            trim[1] + K_ALPHA * e_alpha + KI_ALPHA * integral[0] + K_Q * y[Q].to_degrees(),
            trim[2] + K_PHI * e_phi + KI_PHI * integral[1] + K_P * y[P].to_degrees(),
            trim[3] - K_BETA * y[BETA].to_degrees() + K_R * y[R].to_degrees(),
        ];
        let reference = m.reference_rad;
        s.send_with(m.frame, s.clip(u), |c| c.reference_rad = reference)?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut dir = None;
    let (mut core, mut fifo, mut place) = (None, None, false);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--core" => core = it.next().and_then(|v| v.parse().ok()),
            "--fifo" => fifo = it.next().and_then(|v| v.parse().ok()),
            "--place" => place = true,
            _ => dir = Some(a.clone()),
        }
    }
    let Some(dir) = dir else {
        eprintln!("usage: pd_controller RUN_DIR [--place] [--core N] [--fifo PRIO]");
        return ExitCode::from(2);
    };
    match run(&dir, place, core, fifo) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pd_controller: {}", hil_client::error_chain(e.as_ref()));
            ExitCode::FAILURE
        }
    }
}
