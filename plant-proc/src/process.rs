//! The plant in the process set, and the timing master of the frame chain.
//!
//! Frame k: publish x(t_k); wait for the actuator's frame-k positions; integrate to
//! t_{k+1}. In lockstep the wait has no deadline (a watchdog only). In real-time mode frame
//! k starts at the absolute time t0 + k dt and the positions are due at
//! t0 + (k+1) dt - plant_budget: if they are late the plant integrates with the positions
//! it had (a deadline miss), and the late sample is discarded when it arrives.

use crate::{Plant, PlantError};
use f16_model::{Control, N_STATES};
use frame::{Schedule, TrajectoryDigest};
use ipc::{PlantState, Surfaces, Topic, clock, flags};
use latency::id as m;
use runtime::report::PlantReport;
use runtime::{Ctx, Inbox, Outcome, ProcessError, StageReport};
use scenario::Mode;
use std::time::Duration;

/// Timing of the frame before the one being published.
#[derive(Debug, Clone, Copy, Default)]
struct PrevFrame {
    turnaround_ns: u64,
    hop_in_ns: u64,
    compute_ns: u64,
    missed: bool,
}

/// When frame 0 starts. Frame 0 is due at the launcher's t0 (100 ms after it sent START).
/// A START in hand later than that by the plant's own late-wake threshold (the launcher, a
/// normal-priority process, was not run in time: 69 ms to 1.1 s late under hackbench here)
/// would make every frame up to now a miss before the plant could run one, a burst that
/// says nothing of the chain: frame 0 then starts one period after receipt, and the report
/// and a warning say so. Lockstep has no t0 to be late for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct FirstFrame {
    /// Frame 0's start [monotonic ns].
    t0_ns: u64,
    /// How late START was in hand against its t0 [ns] (0 in lockstep or on time).
    start_late_ns: u64,
    /// Frame 0 starts on receipt, not at t0.
    rebased: bool,
}

impl FirstFrame {
    fn of(mode: Mode, t0_sent_ns: u64, received_ns: u64, woke_late_ns: u64, dt_ns: u64) -> Self {
        let start_late_ns = if mode == Mode::Realtime {
            received_ns.saturating_sub(t0_sent_ns)
        } else {
            0
        };
        let rebased = mode == Mode::Realtime && start_late_ns >= woke_late_ns;
        Self {
            t0_ns: if rebased {
                received_ns + dt_ns
            } else {
                t0_sent_ns
            },
            start_late_ns,
            rebased,
        }
    }
}

/// Run the frames, then publish the FINAL state and wait for the launcher's STOP.
pub fn run(ctx: &mut Ctx) -> Result<Outcome, ProcessError> {
    let mode = ctx.mode();
    let mut plant = Plant::new(&ctx.scenario).map_err(|e| ProcessError::Model(e.to_string()))?;
    // Scheduling before the ports, as every stage does (`runtime::drive`): connected means
    // ready to run.
    ctx.enter_schedule();
    let mut inbox = ctx.input::<Surfaces>(Topic::Surfaces, "actuator positions")?;
    let out = ctx.endpoint.publisher::<PlantState>(Topic::State)?;
    let s = &ctx.scenario;
    let schedule = Schedule::of(s);
    let frames = schedule.frames;
    let dt_ns = schedule.period_ns;
    let spin_ns = (s.pipeline.realtime.spin_us * 1e3).round() as u64;
    let abort_after = s.pipeline.abort_after_consecutive_misses;
    // A frame the plant itself started too late (the machine did not run it) says nothing
    // about its peers: it neither counts towards nor resets the stopped-peer rule. The
    // threshold is the miss attribution's `plant_woke_late` (half the frame's budget).
    let woke_late_ns = schedule.deadline_budget_ns / 2;
    let mut applied: Control = plant.trim().control;
    let mut stats = runtime::stats::LiveStats::new(
        &ctx.endpoint,
        0,
        &[
            m::TURNAROUND,
            m::HOP_ACTUATOR_PLANT,
            m::COMPUTE_PLANT,
            m::WAKE_LATE_PLANT,
        ],
        ctx.scenario.rates.base_rate_hz,
    )?;
    let t0_sent = ctx.wait_start()?;
    let start = FirstFrame::of(mode, t0_sent, clock::monotonic_ns(), woke_late_ns, dt_ns);
    let (t0, start_late_ns) = (start.t0_ns, start.start_late_ns);
    if start.rebased {
        ctx.warnings.push(format!(
            "the launcher's START came {:.1} ms after its t0: frame 0 started on receipt, not at t0 (no frame was missed for it)",
            start_late_ns as f64 / 1e6
        ));
    }
    let watchdog = ctx.watchdog();
    let batched = schedule.batches_wakeups();

    let mut digest = TrajectoryDigest::new();
    let mut prev = PrevFrame::default();
    let (mut misses, mut consecutive) = (0u64, 0u64);
    let mut max_wake_late = 0u64;
    let mut diverged: Option<(f64, String)> = None;
    let mut stalled: Option<String> = None;
    let mut k = 0u64;
    while k < frames {
        let scheduled = t0 + k * dt_ns;
        let wake_late_ns = if mode == Mode::Realtime {
            runtime::sched::sleep_until(scheduled, spin_ns);
            clock::monotonic_ns().saturating_sub(scheduled)
        } else {
            0
        };
        max_wake_late = max_wake_late.max(wake_late_ns);
        digest.push(plant.state());
        let sample = state_sample(&plant, &applied, &prev, wake_late_ns, misses, &inbox, 0);
        let published = if batched {
            out.send_deferred(sample, k, plant.time_s())?
        } else {
            out.send(sample, k, plant.time_s())?
        };

        let deadline =
            (mode == Mode::Realtime).then(|| t0 + k * dt_ns + schedule.deadline_budget_ns);
        let got = inbox.next_or_wake(k, deadline, watchdog, || out.wake())?;
        prev = match got {
            Some(r) if r.sample.header.frame == k && !r.is_final() => {
                applied = Control::from_array(r.sample.positions);
                consecutive = 0;
                PrevFrame {
                    turnaround_ns: r.recv_ns.saturating_sub(published),
                    hop_in_ns: r.hop_ns(),
                    ..PrevFrame::default()
                }
            }
            _ => {
                // Deadline passed: hold the last positions (lockstep never gets here).
                misses += 1;
                if wake_late_ns < woke_late_ns {
                    consecutive += 1;
                }
                if consecutive >= abort_after {
                    // This frame still gets the held positions; the run ends after it.
                    stalled = Some(format!(
                        "{consecutive} consecutive deadline misses at frame {k}: the actuator positions stopped arriving"
                    ));
                }
                PrevFrame {
                    missed: true,
                    ..PrevFrame::default()
                }
            }
        };
        let c0 = clock::monotonic_ns();
        let stepped = plant.step(&applied);
        prev.compute_ns = clock::monotonic_ns() - c0;
        k += 1;
        if !prev.missed {
            stats.record(m::TURNAROUND, prev.turnaround_ns);
            stats.record(m::HOP_ACTUATOR_PLANT, prev.hop_in_ns);
        }
        stats.record(m::COMPUTE_PLANT, prev.compute_ns);
        if mode == Mode::Realtime {
            stats.record(m::WAKE_LATE_PLANT, wake_late_ns);
        }
        stats.frames = k;
        stats.misses = misses;
        stats.late_discarded = inbox.counters.late;
        stats.rejected = inbox.counters.rejected();
        stats.tick(k, plant.time_s(), false)?;
        match stepped {
            Ok(()) => {}
            Err(PlantError::Diverged { t_s, reason }) => {
                diverged = Some((t_s, reason));
                break;
            }
            Err(e) => return Err(ProcessError::Model(e.to_string())),
        }
        if stalled.is_some() {
            break;
        }
    }
    // The FINAL marker: x(t_k) after the last frame, carrying that frame's timing.
    let fin = flags::FINAL
        | if diverged.is_some() {
            flags::DIVERGED
        } else {
            0
        };
    let last = state_sample(&plant, &applied, &prev, 0, misses, &inbox, fin);
    out.send(last, k, plant.time_s())?;
    stats.misses = misses;
    stats.tick(k, plant.time_s(), true)?;
    if let Some(why) = stalled {
        // Everyone downstream got the FINAL state and ends normally; the plant fails,
        // reporting the frames it ran (the monitor may have rebuilt fewer).
        ctx.frames_handled = k;
        return Err(ProcessError::Stalled(why));
    }
    ctx.wait_stop(Duration::from_secs(10))?;
    Ok(Outcome {
        frames: k,
        inbox: inbox.counters,
        extra: StageReport::Plant(PlantReport {
            trajectory_digest: digest.hex(),
            misses,
            late_discarded: inbox.counters.late,
            max_wake_late_ns: max_wake_late,
            start_late_ns,
            diverged_at_s: diverged.as_ref().map(|d| d.0),
            diverged_reason: diverged.map(|d| d.1),
        }),
    })
}

fn state_sample(
    plant: &Plant,
    applied: &Control,
    prev: &PrevFrame,
    wake_late_ns: u64,
    misses: u64,
    inbox: &Inbox<Surfaces>,
    extra_flags: u32,
) -> PlantState {
    let mut state = [0.0; N_STATES];
    state.copy_from_slice(plant.state());
    PlantState {
        state,
        effectiveness: plant.aero_adjust().effectiveness,
        applied_prev: applied.as_array(),
        turnaround_prev_ns: prev.turnaround_ns,
        hop_in_prev_ns: prev.hop_in_ns,
        compute_prev_ns: prev.compute_ns,
        wake_late_ns,
        flags: extra_flags | if prev.missed { flags::PREV_MISSED } else { 0 },
        misses: misses as u32,
        late_discarded: inbox.counters.late as u32,
        rejected: inbox.counters.rejected() as u32,
        ..PlantState::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_start_in_hand_before_t0_keeps_t0() {
        // START in hand 100 ms before t0, as the launcher means it.
        let f = FirstFrame::of(Mode::Realtime, 1_000 * MS, 900 * MS, 450_000, MS);
        assert_eq!(
            (f.t0_ns, f.start_late_ns, f.rebased),
            (1_000 * MS, 0, false)
        );
    }

    #[test]
    fn a_start_late_by_less_than_the_late_wake_threshold_keeps_t0() {
        // 0.4 ms late: frame 0 is a little late, as a late timer would make it.
        let f = FirstFrame::of(
            Mode::Realtime,
            1_000 * MS,
            1_000 * MS + 400_000,
            450_000,
            MS,
        );
        assert_eq!(f.t0_ns, 1_000 * MS);
        assert_eq!(f.start_late_ns, 400_000);
        assert!(!f.rebased);
    }

    #[test]
    fn a_start_late_by_the_threshold_or_more_starts_frame_0_a_period_after_receipt() {
        let received = 1_000 * MS + 250 * MS;
        let f = FirstFrame::of(Mode::Realtime, 1_000 * MS, received, 450_000, MS);
        assert_eq!(f.t0_ns, received + MS);
        assert_eq!(f.start_late_ns, 250 * MS);
        assert!(f.rebased);
    }

    #[test]
    fn lockstep_has_no_t0_to_be_late_for() {
        let f = FirstFrame::of(Mode::Lockstep, 1_000 * MS, 2_000 * MS, 450_000, MS);
        assert_eq!(
            (f.t0_ns, f.start_late_ns, f.rebased),
            (1_000 * MS, 0, false)
        );
    }
}
