//! The actuators in the process set: publish each frame's surface positions. In real time
//! every frame waits for the controller's sample (the command in force); in lockstep only
//! controller frames do, and the frames in between step with the command in force without
//! waiting (their positions depend on nothing newer, so the result is the same).

use crate::Actuator;
use f16_model::Control;
use ipc::{Command, Surfaces, Topic, clock, flags, measurement as m};
use runtime::{Ctx, Outcome, ProcessError};

/// Run until the controller's FINAL marker, then wait for the launcher's STOP.
pub fn run(ctx: &mut Ctx) -> Result<Outcome, ProcessError> {
    let trim = ctx
        .scenario
        .trim()
        .map_err(|e| ProcessError::Model(format!("initial trim: {e}")))?;
    let mut inbox = ctx.input::<Command>(Topic::Command, "command")?;
    let out = ctx.endpoint.publisher::<Surfaces>(Topic::Surfaces)?;
    let mut actuator = Actuator::new(&ctx.scenario, &trim.control);
    let mut stats = runtime::stats::LiveStats::new(
        &ctx.endpoint,
        3,
        &[m::HOP_CONTROLLER_ACTUATOR, m::COMPUTE_ACTUATOR],
    )?;
    let dt = ctx.scenario.base_period_s();
    let step = ctx.scenario.command_step();
    let frames = ctx.scenario.frames();
    ctx.enter_realtime();
    ctx.wait_start()?;
    let watchdog = ctx.watchdog();
    let mut frame = 0u64;
    let mut command = trim.control;
    loop {
        // Past the last frame only the FINAL marker is left to wait for.
        let wait = frame.is_multiple_of(step) || frame >= frames;
        let (k, hop_in_ns) = if wait {
            let Some(r) = inbox.next(frame, None, watchdog)? else {
                continue;
            };
            let k = r.sample.header.frame;
            if r.is_final() {
                let s = Surfaces {
                    flags: flags::FINAL,
                    ..Surfaces::default()
                };
                out.send(s, k, k as f64 * dt)?;
                break;
            }
            command = Control::from_array(r.sample.command);
            (k, Some(r.hop_ns()))
        } else {
            (frame, None)
        };
        let t0 = clock::monotonic_ns();
        let positions = actuator.step(&command);
        let s = Surfaces {
            positions: positions.as_array(),
            hop_in_ns: hop_in_ns.unwrap_or(0),
            compute_ns: clock::monotonic_ns() - t0,
            flags: if hop_in_ns.is_some() {
                flags::COMMAND_RECEIVED
            } else {
                0
            },
            rejected: inbox.counters.rejected() as u32,
            ..Surfaces::default()
        };
        out.send(s, k, k as f64 * dt)?;
        frame = k + 1;
        if let Some(h) = hop_in_ns {
            stats.record(0, h);
        }
        stats.record(1, s.compute_ns);
        stats.frame_done(k, k as f64 * dt, inbox.counters.rejected())?;
    }
    ctx.finish(
        &mut stats,
        frame,
        inbox.counters,
        serde_json::json!({ "delay_frames": actuator.delay_frames() }),
    )
}
