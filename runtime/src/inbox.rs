//! Validated input: every sample a process acts on belongs to this run, is the frame it
//! expects, and holds finite values. Anything else is counted and rejected, never used.

use crate::signals;
use ipc::{Sample, Sub, clock, flags};
use std::time::{Duration, Instant};

/// Why a wait ended without a sample.
#[derive(Debug, thiserror::Error)]
pub enum WaitError {
    /// Nothing valid arrived within the watchdog time.
    #[error("no {what} for {waited_s:.1} s while waiting for frame {frame} (watchdog)")]
    Watchdog {
        /// What was awaited.
        what: String,
        /// Frame awaited.
        frame: u64,
        /// Seconds waited.
        waited_s: f64,
    },
    /// A frame was skipped in lockstep, where every frame must arrive in order.
    #[error(
        "{what}: got frame {got} while expecting frame {expected} (lockstep needs every frame in order)"
    )]
    OutOfOrder {
        /// Topic.
        what: String,
        /// Frame expected.
        expected: u64,
        /// Frame received.
        got: u64,
    },
    /// A signal asked the process to stop.
    #[error("stopped by {}", signals::name(signals::stop_signal()))]
    Stopped,
    /// The transport failed.
    #[error(transparent)]
    Ipc(#[from] ipc::IpcError),
}

/// Waits a stage sleeps through without spinning after a spin that came up empty.
const SPIN_PROBE: u32 = 16;

pub use rundir::process::InboxCounters;

/// A sample with its receive time.
#[derive(Debug, Clone, Copy)]
pub struct Received<T> {
    /// The sample.
    pub sample: T,
    /// CLOCK_MONOTONIC at receipt [ns].
    pub recv_ns: u64,
}

impl<T: Sample> Received<T> {
    /// Receive time minus the sender's publish time [ns].
    pub fn hop_ns(&self) -> u64 {
        self.recv_ns.saturating_sub(self.sample.header().publish_ns)
    }

    /// Whether it is the run's FINAL marker.
    pub fn is_final(&self) -> bool {
        self.sample.flags() & flags::FINAL != 0
    }
}

/// One validated input topic.
pub struct Inbox<T: Sample> {
    sub: Sub<T>,
    run_id: u64,
    strict_order: bool,
    poll: bool,
    /// Spin this long before sleeping (0: never) [ns].
    spin_ns: u64,
    /// Waits left before the next spin probe when the last wait outlasted the spin.
    skip_spins: u32,
    what: &'static str,
    /// The schedule and the stage whose skipped inputs and steps to count.
    stage: Option<(frame::Schedule, frame::Process)>,
    /// Counters so far.
    pub counters: InboxCounters,
}

impl<T: Sample> Inbox<T> {
    /// Validate samples of `run_id`; `strict_order` (lockstep) makes a skipped frame a fault;
    /// `poll` yields the CPU between polls instead of sleeping on the event.
    pub fn new(
        sub: Sub<T>,
        run_id: ipc::RunId,
        strict_order: bool,
        poll: bool,
        what: &'static str,
    ) -> Self {
        Self {
            sub,
            run_id: run_id.get(),
            strict_order,
            poll,
            spin_ns: 0,
            skip_spins: 0,
            what,
            stage: None,
            counters: InboxCounters::default(),
        }
    }

    /// Count, of the frames skipped, the inputs `role` waits for and the steps its model
    /// takes under `schedule` ([`InboxCounters::skipped_inputs`], `skipped_steps`): what the
    /// run's accounting explains missing measurements with.
    pub fn skips_of(mut self, schedule: frame::Schedule, role: frame::Process) -> Self {
        self.stage = Some((schedule, role));
        self
    }

    /// Spin up to `spin_ns` on the queue before sleeping on the event (`wait = "spin"`).
    pub fn with_spin(mut self, spin_ns: u64) -> Self {
        self.spin_ns = spin_ns;
        self
    }

    /// Spin on the queue up to the spin budget, unless a recent wait showed the budget too
    /// short: then sleep at once, and probe again every [`SPIN_PROBE`]th wait.
    fn spin(&mut self, expected: u64) -> Result<Option<Received<T>>, WaitError> {
        if self.spin_ns == 0 {
            return Ok(None);
        }
        if self.skip_spins > 0 {
            self.skip_spins -= 1;
            return Ok(None);
        }
        let until = clock::monotonic_ns() + self.spin_ns;
        while clock::monotonic_ns() < until {
            if let Some(r) = self.drain(expected)? {
                return Ok(Some(r));
            }
            std::hint::spin_loop();
        }
        self.skip_spins = SPIN_PROBE;
        Ok(None)
    }

    /// Publishers and subscribers of its topic right now.
    pub fn connections(&self) -> (usize, usize) {
        self.sub.connections()
    }

    /// The next valid sample of frame `expected` (or later, in real-time mode; or a FINAL
    /// marker), waiting at most until `deadline_ns` (CLOCK_MONOTONIC) if given, else until
    /// the watchdog fires. `Ok(None)` means the deadline passed.
    pub fn next(
        &mut self,
        expected: u64,
        deadline_ns: Option<u64>,
        watchdog: Duration,
    ) -> Result<Option<Received<T>>, WaitError> {
        self.next_or_wake(expected, deadline_ns, watchdog, || Ok(()))
    }

    /// [`Inbox::next`], calling `before_sleep` each time the sample is not there yet and
    /// the process is about to sleep for it: where a lockstep stage wakes its own
    /// subscribers ([`ipc::Pub::wake`]), so that they wake once per batch.
    pub fn next_or_wake(
        &mut self,
        expected: u64,
        deadline_ns: Option<u64>,
        watchdog: Duration,
        mut before_sleep: impl FnMut() -> Result<(), ipc::IpcError>,
    ) -> Result<Option<Received<T>>, WaitError> {
        let started = Instant::now();
        let mut spun = false;
        loop {
            if let Some(r) = self.drain(expected)? {
                return Ok(Some(r));
            }
            if signals::stop_requested() {
                return Err(WaitError::Stopped);
            }
            let now = clock::monotonic_ns();
            let slice = match deadline_ns {
                Some(d) if now >= d => return Ok(None),
                Some(d) => Duration::from_nanos(d - now).min(Duration::from_millis(50)),
                None => {
                    if started.elapsed() > watchdog {
                        return Err(WaitError::Watchdog {
                            what: self.what.to_string(),
                            frame: expected,
                            waited_s: started.elapsed().as_secs_f64(),
                        });
                    }
                    Duration::from_millis(50)
                }
            };
            before_sleep()?;
            if !spun {
                spun = true;
                if let Some(r) = self.spin(expected)? {
                    return Ok(Some(r));
                }
                continue;
            }
            if self.poll {
                // SAFETY: sched_yield has no preconditions.
                unsafe { libc::sched_yield() };
                continue;
            }
            self.sub.wait(slice)?;
        }
    }

    /// The first valid sample queued now (the invalid ones before it counted and dropped),
    /// or `None` when the queue is empty.
    fn drain(&mut self, expected: u64) -> Result<Option<Received<T>>, WaitError> {
        while let Some(sample) = self.sub.try_recv()? {
            let recv_ns = clock::monotonic_ns();
            if let Some(r) = self.check(sample, expected, recv_ns)? {
                return Ok(Some(r));
            }
        }
        Ok(None)
    }

    fn check(
        &mut self,
        s: T,
        expected: u64,
        recv_ns: u64,
    ) -> Result<Option<Received<T>>, WaitError> {
        let h = s.header();
        if h.run_id != self.run_id {
            self.counters.wrong_run += 1;
            return Ok(None);
        }
        let fin = s.flags() & flags::FINAL != 0;
        if !fin && !s.is_finite() {
            self.counters.non_finite += 1;
            return Ok(None);
        }
        if h.frame < expected && !fin {
            self.counters.late += 1;
            return Ok(None);
        }
        if h.frame > expected && !fin {
            if self.strict_order {
                return Err(WaitError::OutOfOrder {
                    what: self.what.to_string(),
                    expected,
                    got: h.frame,
                });
            }
            self.counters.skipped += h.frame - expected;
            if let Some((schedule, role)) = &self.stage {
                // Rare (a queue overflowed), and as long as the frames skipped.
                for k in expected..h.frame {
                    self.counters.skipped_inputs += u64::from(schedule.consumes(*role, k));
                    self.counters.skipped_steps += u64::from(schedule.runs(*role, k));
                }
            }
        }
        self.counters.accepted += 1;
        Ok(Some(Received { sample: s, recv_ns }))
    }
}
