//! One loop for the stages downstream of the plant (sensor, controller, actuator): wait for
//! the frame's input as the [`Schedule`] says, step the model, publish, and forward the
//! FINAL marker. Each process only says how its samples map to its model's types.

use crate::report::StageReport;
use crate::stats::LiveStats;
use crate::{Ctx, Outcome, ProcessError};
use frame::{Schedule, Stage};
use ipc::{Sample, clock};
use scenario::Process;

/// How a downstream stage's model meets its topics.
pub trait Shell {
    /// The model.
    /// A step that fails (a hosted FMU's call returned an error) ends the process with
    /// [`ProcessError::Model`] naming it.
    type Model: Stage<Error: std::fmt::Display>;
    /// The sample it consumes.
    type In: Sample;
    /// The sample it publishes.
    type Out: Sample;
    /// Which process this is.
    const PROCESS: Process;
    /// What its input is, for messages ("plant state").
    const INPUT: &'static str;
    /// Its measurement of the hop into it (`latency::id`).
    const HOP_IN: u32;
    /// Its measurement of its compute time (`latency::id`).
    const COMPUTE: u32;

    /// The model.
    fn model(&mut self) -> &mut Self::Model;
    /// The model's input from a sample.
    fn decode(&self, sample: &Self::In) -> <Self::Model as Stage>::Input;
    /// The sample of a step's output (timing fields are set by the loop).
    fn encode(&mut self, output: &<Self::Model as Stage>::Output) -> Self::Out;
    /// The sample of a frame on which the model does not run, from the last one.
    fn in_force(&self, last: &Self::Out) -> Self::Out;
    /// The FINAL marker to forward, from the one received and the last sample sent.
    fn final_marker(&self, received: &Self::In, last: &Self::Out) -> Self::Out;
    /// Write the frame's timing into the sample: the hop into this stage (when it received
    /// a sample this frame), its compute time, and the samples it rejected so far.
    fn set_timing(sample: &mut Self::Out, hop_ns: Option<u64>, compute_ns: u64, rejected: u32);
    /// What only this stage reports.
    fn report(&self) -> StageReport;
    /// After a frame on which the model did not run and before one on which it does
    /// ([`Schedule::rehearses`]), with the frame's sample out: warm the model's next step.
    fn rehearse(&mut self) {}
    /// After the last frame, before the report (e.g. save what the model learned).
    fn at_end(&mut self) -> Result<(), ProcessError> {
        Ok(())
    }
}

/// Run a downstream stage until the plant's FINAL marker, then wait for the launcher's STOP.
///
/// `input` is the model input in force before the first one arrives and `last` the sample
/// in force before the first step (the trim command for the actuator and the controller).
pub fn drive<S: Shell>(
    ctx: &mut Ctx,
    mut shell: S,
    mut input: <S::Model as Stage>::Input,
    mut last: S::Out,
) -> Result<Outcome, ProcessError> {
    let schedule = Schedule::of(&ctx.scenario);
    let role = S::PROCESS;
    // Scheduling first (SCHED_FIFO, core, mlockall), then the ports: the launcher starts
    // the run once every port is connected, so a connected stage is one that can run. The
    // other way round, under hackbench's hundreds of processes a stage still in mlockall
    // at normal priority missed the first 700 frames (no_positions).
    ctx.enter_schedule();
    let mut inbox = ctx
        .input::<S::In>(S::In::TOPIC, S::INPUT)?
        .skips_of(schedule, role);
    let out = ctx.endpoint.publisher::<S::Out>(S::Out::TOPIC)?;
    let mut stats = LiveStats::new(
        &ctx.endpoint,
        role.index() as u32,
        &[S::HOP_IN, S::COMPUTE],
        ctx.scenario.rates.base_rate_hz,
    )?;
    let dt = ctx.scenario.base_period_s();
    ctx.wait_start()?;
    let watchdog = ctx.watchdog();
    let batched = schedule.batches_wakeups();
    let mut frame = 0u64;
    loop {
        let (k, hop_ns) = if schedule.consumes(role, frame) {
            let Some(r) = inbox.next_or_wake(frame, None, watchdog, || out.wake())? else {
                continue;
            };
            let k = r.sample.header().frame;
            if r.is_final() {
                out.send(shell.final_marker(&r.sample, &last), k, k as f64 * dt)?;
                break;
            }
            input = shell.decode(&r.sample);
            (k, Some(r.hop_ns()))
        } else {
            (frame, None)
        };
        let t0 = clock::monotonic_ns();
        let runs = schedule.runs(role, k);
        let mut sample = if runs {
            let output = match shell.model().step(k, &input) {
                Ok(o) => o,
                Err(e) => return Err(ProcessError::Model(e.to_string())),
            };
            shell.encode(&output)
        } else {
            shell.in_force(&last)
        };
        let compute_ns = clock::monotonic_ns() - t0;
        S::set_timing(
            &mut sample,
            hop_ns,
            compute_ns,
            inbox.counters.rejected() as u32,
        );
        if schedule.publishes(role, k) {
            if batched {
                out.send_deferred(sample, k, k as f64 * dt)?;
            } else {
                out.send(sample, k, k as f64 * dt)?;
            }
        }
        last = sample;
        frame = k + 1;
        if let Some(h) = hop_ns {
            stats.record(S::HOP_IN, h);
        }
        if runs {
            stats.record(S::COMPUTE, compute_ns);
        }
        stats.frame_done(k, k as f64 * dt, inbox.counters.rejected())?;
        if schedule.rehearses(role, k) {
            shell.rehearse();
        }
    }
    shell.at_end()?;
    let extra = shell.report();
    ctx.finish(&mut stats, frame, inbox.counters, extra)
}
