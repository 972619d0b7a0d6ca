//! The sensor in the process set: for each plant state, publish its measurement.

use crate::Sensor;
use ipc::{Measurement, PlantState, Topic, clock, flags, measurement as m};
use runtime::{Ctx, Outcome, ProcessError};

/// Run until the plant's FINAL marker, then wait for the launcher's STOP.
pub fn run(ctx: &mut Ctx) -> Result<Outcome, ProcessError> {
    let mut inbox = ctx.input::<PlantState>(Topic::State, "plant state")?;
    let out = ctx.endpoint.publisher::<Measurement>(Topic::Measurement)?;
    let mut sensor = Sensor::new(&ctx.scenario);
    let mut stats = runtime::stats::LiveStats::new(
        &ctx.endpoint,
        1,
        &[m::HOP_PLANT_SENSOR, m::COMPUTE_SENSOR],
    )?;
    let dt = ctx.scenario.base_period_s();
    ctx.enter_realtime();
    ctx.wait_start()?;
    let watchdog = ctx.watchdog();
    let mut frame = 0u64;
    loop {
        let Some(r) = inbox.next(frame, None, watchdog)? else {
            continue;
        };
        let k = r.sample.header.frame;
        if r.is_final() {
            let m = Measurement {
                flags: flags::FINAL | (r.sample.flags & flags::DIVERGED),
                ..Measurement::default()
            };
            out.send(m, k, k as f64 * dt)?;
            break;
        }
        let t0 = clock::monotonic_ns();
        let y = sensor.measure(&r.sample.state);
        let m = Measurement {
            measured: y,
            hop_in_ns: r.hop_ns(),
            compute_ns: clock::monotonic_ns() - t0,
            rejected: inbox.counters.rejected() as u32,
            ..Measurement::default()
        };
        out.send(m, k, k as f64 * dt)?;
        frame = k + 1;
        stats.record(0, m.hop_in_ns);
        stats.record(1, m.compute_ns);
        stats.frame_done(k, k as f64 * dt, inbox.counters.rejected())?;
    }
    ctx.finish(&mut stats, frame, inbox.counters, serde_json::json!({}))
}
