//! The controller in the process set: on controller frames (k mod decimation = 0) step the
//! law and publish the fresh command. In real time it also publishes the command in force
//! on every other frame, so each frame's chain runs through all four stages and every hop
//! is measured every frame; in lockstep it publishes only fresh commands, and the actuator
//! steps the frames in between on its own (the pipeline's data dependency allows it: those
//! positions depend on nothing newer), which takes three hops off most frames' path.

use crate::Controller;
use ipc::{Command, Measurement, Topic, clock, flags, measurement as m};
use runtime::{Ctx, Outcome, ProcessError};

/// Run until the sensor's FINAL marker, then wait for the launcher's STOP.
pub fn run(ctx: &mut Ctx) -> Result<Outcome, ProcessError> {
    let trim = ctx
        .scenario
        .trim()
        .map_err(|e| ProcessError::Model(format!("initial trim: {e}")))?;
    let mut inbox = ctx.input::<Measurement>(Topic::Measurement, "measurement")?;
    let out = ctx.endpoint.publisher::<Command>(Topic::Command)?;
    let mut controller = Controller::with_trim(&ctx.scenario, &trim);
    let mut stats = runtime::stats::LiveStats::new(
        &ctx.endpoint,
        2,
        &[m::HOP_SENSOR_CONTROLLER, m::COMPUTE_CONTROLLER],
    )?;
    let decimation = ctx.scenario.decimation();
    let every_frame = ctx.scenario.command_step() == 1;
    let dt = ctx.scenario.base_period_s();
    ctx.enter_realtime();
    ctx.wait_start()?;
    let watchdog = ctx.watchdog();
    let mut frame = 0u64;
    let mut last = Command {
        command: trim.control.as_array(),
        ..Command::default()
    };
    let (mut steps, mut held) = (0u64, 0u64);
    loop {
        let Some(r) = inbox.next(frame, None, watchdog)? else {
            continue;
        };
        let k = r.sample.header.frame;
        if r.is_final() {
            let c = Command {
                flags: flags::FINAL,
                ..last
            };
            out.send(c, k, k as f64 * dt)?;
            break;
        }
        let t0 = clock::monotonic_ns();
        let mut c = Command { flags: 0, ..last };
        if k % decimation == 0 {
            let o = controller.step(&r.sample.measured);
            steps += 1;
            held += u64::from(o.held);
            c = Command {
                command: o.command.as_array(),
                reference_rad: o.reference_rad,
                virtual_rates_rad_s: o.virtual_rates_rad_s,
                nn1_output: o.nn1_output,
                nn2_output: o.nn2_output,
                eps1: o.eps1,
                eps2: o.eps2,
                nn_norms: o.nn_norms,
                condition: o.condition,
                flags: flags::FRESH | if o.held { flags::HELD } else { 0 },
                saturated: o
                    .saturated
                    .iter()
                    .enumerate()
                    .map(|(i, s)| u32::from(*s) << i)
                    .sum(),
                ..Command::default()
            };
        }
        c.hop_in_ns = r.hop_ns();
        c.rejected = inbox.counters.rejected() as u32;
        c.compute_ns = clock::monotonic_ns() - t0;
        if every_frame || k.is_multiple_of(decimation) {
            out.send(c, k, k as f64 * dt)?;
        }
        last = c;
        frame = k + 1;
        stats.record(0, c.hop_in_ns);
        if c.flags & flags::FRESH != 0 {
            stats.record(1, c.compute_ns);
        }
        stats.frame_done(k, k as f64 * dt, inbox.counters.rejected())?;
    }
    ctx.finish(
        &mut stats,
        frame,
        inbox.counters,
        serde_json::json!({ "controller_steps": steps, "held_steps": held }),
    )
}
