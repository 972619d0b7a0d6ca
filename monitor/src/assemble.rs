//! Rebuild the frames of a run from its topics, and explain its deadline misses.

use f16_model::Control;
use frame::{FrameRecord, Schedule};
use ipc::{Command, Measurement, PlantState, Surfaces, flags};
use std::collections::BTreeMap;

/// A frame rebuilt from the topics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rebuilt {
    /// The frame as the chain ran it (with the sensor's measurement when it arrived).
    pub record: FrameRecord,
    /// When the plant published x(t_k) (CLOCK_MONOTONIC) [ns].
    pub published_ns: u64,
}

pub use rundir::deadline::{Miss, MissCause};

/// Frames after a miss to wait for its late positions before calling them lost.
const LATE_WAIT_FRAMES: u64 = 50;

/// Explain a miss of frame `k`: the plant's wake-up lateness against the frame's budget
/// (`budget_ns`: publish to deadline); else, if the actuator published before the
/// deadline, the actuator -> plant hop (the one hop of a late frame nobody measures); else
/// the slowest stage of the chain.
pub fn attribute(
    k: u64,
    state: &PlantState,
    m: Option<&Measurement>,
    c: Option<&Command>,
    s: Option<&Surfaces>,
    budget_ns: u64,
    remote: bool,
) -> Miss {
    let us = |v: u64| v as f64 / 1e3;
    let hops = [
        m.map(|m| m.hop_in_ns),
        c.map(|c| c.hop_in_ns),
        s.map(|s| s.hop_in_ns),
    ];
    let comp = [
        m.map(|m| m.compute_ns),
        c.map(|c| c.compute_ns),
        s.map(|s| s.compute_ns),
    ];
    let wake = state.wake_late_ns;
    let deadline_ns = state.header.publish_ns.saturating_sub(wake) + budget_ns;
    let ahead = s.map(|s| deadline_ns as i64 - s.header.publish_ns as i64);
    use MissCause::*;
    let local = [
        (HopPlantSensor, "the plant -> sensor hop"),
        (ComputeSensor, "the sensor's compute"),
        (HopSensorController, "the sensor -> controller hop"),
        (ComputeController, "the controller's compute"),
        (HopControllerActuator, "the controller -> actuator hop"),
        (ComputeActuator, "the actuator's compute"),
    ];
    // Across the link the plant host's command comes from its link: its hop is sensor ->
    // link and its "compute" the round trip to the controller host and back.
    let across = [
        local[0],
        local[1],
        (HopSensorLink, "the sensor -> link hop"),
        (
            Link,
            "the link's round trip (the network both ways and the controller host)",
        ),
        (HopLinkActuator, "the link -> actuator hop"),
        local[5],
    ];
    let names = if remote { across } else { local };
    let parts = [hops[0], comp[0], hops[1], comp[1], hops[2], comp[2]];
    let slowest = parts
        .iter()
        .enumerate()
        .filter_map(|(i, v)| v.map(|v| (i, v)))
        .max_by_key(|(_, v)| *v);
    let woke_late = (
        PlantWokeLate,
        format!(
            "the plant woke {:.0} us late (its timer; the machine's scheduler)",
            us(wake)
        ),
    );
    let (cause, explanation) = match slowest {
        _ if wake >= budget_ns / 2 => woke_late,
        _ if ahead.is_some_and(|a| a > 0) => (
            HopActuatorPlant,
            format!(
                "the actuator published the positions {:.0} us before the deadline; \
                 the actuator -> plant hop took longer than that",
                us(ahead.unwrap_or(0) as u64)
            ),
        ),
        _ if slowest.is_none_or(|(_, v)| wake >= v) && s.is_some() => woke_late,
        _ if s.is_none() => (
            NoPositions,
            format!(
                "the positions never arrived ({LATE_WAIT_FRAMES} frames later; a stage stopped?)"
            ),
        ),
        Some((i, v)) => (names[i].0, format!("{} took {:.0} us", names[i].1, us(v))),
        None => (NoPositions, "no timing known".into()),
    };
    Miss {
        frame: k,
        cause,
        explanation,
        wake_late_ns: wake,
        hops_ns: hops,
        compute_ns: comp,
        published_before_deadline_ns: ahead,
    }
}

/// Frames rebuilt from the state and command topics, in order.
///
/// Frame k needs state k, the command in force (command k when the controller publishes
/// every frame; in lockstep, where it publishes on controller frames only, the one of the
/// frame's controller period) and state k+1 (whose `applied_prev` are the positions the
/// plant applied over frame k). Each topic arrives in order, so a piece is lost for
/// good once a newer sample of its topic is here; that frame is then counted as dropped.
#[derive(Debug, Default)]
pub struct Assembler {
    states: BTreeMap<u64, PlantState>,
    commands: BTreeMap<u64, Command>,
    measurements: BTreeMap<u64, Measurement>,
    surfaces: BTreeMap<u64, Surfaces>,
    next: u64,
    dropped: u64,
    budget_ns: u64,
    /// Frames between commands: 1, or the decimation when only fresh ones are published.
    command_step: u64,
    /// Misses of frames that could not be rebuilt (a sample lost upstream), explained from
    /// what did arrive.
    unrecorded_misses: Vec<Miss>,
    /// The command of the last frame rebuilt: what the actuator holds when a missed frame's
    /// command never comes (a stage upstream of it stopped).
    last_command: Option<Command>,
    /// The run is over: nothing more will arrive, so nothing is waited for.
    closed: bool,
    /// The controller is on another host: the command's timing is the link's.
    remote: bool,
    /// The last miss explained, to tell a frame queued behind it.
    last_miss: Option<Miss>,
}

/// Remove the entries of frames up to `k` from the front: O(log n) per frame rebuilt,
/// where a `retain` over the map made a batch of n frames cost O(n^2) (the recorder spent
/// half its time there when it caught up with a lockstep run).
fn drop_through<V>(map: &mut BTreeMap<u64, V>, k: u64) {
    while let Some(e) = map.first_entry() {
        if *e.key() > k {
            break;
        }
        e.remove();
    }
}

impl Assembler {
    /// An assembler for a run of `schedule`: commands every `command_step` frames, misses
    /// explained against the frame's deadline budget.
    pub fn new(schedule: &Schedule) -> Self {
        Self {
            remote: schedule.controller == frame::ControllerSlot::Remote,
            ..Self::with(schedule.deadline_budget_ns, schedule.command_step())
        }
    }

    /// An assembler that explains misses against a frame budget (publish to deadline) of
    /// `budget_ns`, with a command every `command_step` frames.
    pub fn with(budget_ns: u64, command_step: u64) -> Self {
        Self {
            budget_ns,
            command_step: command_step.max(1),
            ..Self::default()
        }
    }

    /// The frame of the command in force during frame `k`.
    pub(crate) fn command_frame(&self, k: u64) -> u64 {
        k - k % self.command_step.max(1)
    }

    /// Forget the command of frame `k` once no later frame needs it.
    fn release_command(&mut self, k: u64) {
        let ck = self.command_frame(k);
        if self.command_frame(k + 1) != ck {
            self.commands.remove(&ck);
        }
    }

    /// Add a measurement (for explaining misses).
    pub fn push_measurement(&mut self, m: Measurement) {
        if m.header.frame >= self.next {
            self.measurements.insert(m.header.frame, m);
        }
    }

    /// Add surface positions (for explaining misses).
    pub fn push_surfaces(&mut self, s: Surfaces) {
        if s.header.frame >= self.next {
            self.surfaces.insert(s.header.frame, s);
        }
    }

    /// Add a plant state (the FINAL marker included: it closes the last frame).
    pub fn push_state(&mut self, s: PlantState) {
        self.states.insert(s.header.frame, s);
    }

    /// Add a command (not the FINAL marker).
    pub fn push_command(&mut self, c: Command) {
        self.commands.insert(c.header.frame, c);
    }

    /// The next frame to be rebuilt.
    pub fn next_frame(&self) -> u64 {
        self.next
    }

    /// Frame `k` is the next to rebuild and nothing is waiting here: a frame that came
    /// whole (a `hil sim` batch) can be rebuilt at once, without the maps.
    pub(crate) fn idle_at(&self, k: u64) -> bool {
        self.next == k
            && !self.closed
            && self.states.is_empty()
            && self.commands.is_empty()
            && self.measurements.is_empty()
            && self.surfaces.is_empty()
    }

    /// Frame `k` was rebuilt from a sample that carried it whole; `fresh` is its command
    /// when it brought one (otherwise the one kept is still in force).
    pub(crate) fn rebuilt_whole(&mut self, k: u64, fresh: Option<&Command>) {
        self.next = k + 1;
        if let Some(c) = fresh {
            self.last_command = Some(*c);
        }
    }

    /// Keep `c` for the frames of its controller period unless a command of that frame is
    /// here already (a batch's command, when its frames stop coming whole).
    pub(crate) fn keep_command(&mut self, c: Command) {
        if c.header.frame >= self.command_frame(self.next) {
            self.commands.entry(c.header.frame).or_insert(c);
        }
    }

    /// Frames that could not be rebuilt.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// The misses of frames that could not be rebuilt since the last call (in frame order).
    pub fn take_unrecorded_misses(&mut self) -> std::vec::Drain<'_, Miss> {
        self.unrecorded_misses.drain(..)
    }

    /// Nothing more will arrive (the run ended, or was aborted): frames still waiting for
    /// late positions or a command are rebuilt from what is here.
    pub fn close(&mut self) {
        self.closed = true;
    }

    /// The newest plant state received.
    pub fn latest_state(&self) -> Option<&PlantState> {
        self.states.values().next_back()
    }

    /// The next complete frame, if it is here, with the explanation of its miss if it
    /// missed its deadline. A missed frame waits for its late positions (to tell a slow
    /// stage from a late wake-up) for up to 50 frames; a missed frame whose command never
    /// came (a stage upstream of the actuator stopped) is rebuilt with the command the
    /// actuator held, the last one.
    pub fn pop(&mut self) -> Option<(Rebuilt, Option<Miss>)> {
        loop {
            let k = self.next;
            match self.try_frame(k) {
                Next::Frame(r, miss) => return Some((r, miss)),
                Next::Wait => return None,
                Next::Drop => self.drop_frame(k),
            }
        }
    }

    fn try_frame(&mut self, k: u64) -> Next {
        let ck = self.command_frame(k);
        let newer_state = |a: &Self, f: u64| a.states.range(f..).next().is_some();
        let (s, n) = match (self.states.get(&k), self.states.get(&(k + 1))) {
            (Some(s), Some(n)) => (*s, *n),
            (None, _) if newer_state(self, k + 1) => return Next::Drop,
            (Some(_), None) if newer_state(self, k + 2) => return Next::Drop,
            _ => return Next::Wait,
        };
        let missed = n.flags & flags::PREV_MISSED != 0;
        let late = self.surfaces.get(&k).copied();
        let gave_up = self.closed
            || newer_state(self, k + LATE_WAIT_FRAMES)
            || self.surfaces.range(k + 1..).next().is_some()
            || n.flags & flags::FINAL != 0;
        let received = self.commands.get(&ck).copied();
        if received.is_none() && self.commands.range(ck + 1..).next().is_some() {
            return Next::Drop;
        }
        if missed && late.is_none() && !gave_up {
            return Next::Wait;
        }
        // The frame's measurement (the controller's input, on record) comes on a topic of
        // its own and can be drained after the frame's later samples: wait for it unless a
        // newer one came (it was lost) or the run is over.
        let measurement_lost = self.measurements.range(k + 1..).next().is_some()
            || newer_state(self, k + LATE_WAIT_FRAMES);
        if !self.measurements.contains_key(&k) && !measurement_lost && !self.closed {
            return Next::Wait;
        }
        // Between controller frames the command is in force, not fresh.
        let in_force = |c: &Command| c.in_force();
        let c = match received {
            Some(c) if ck == k => c,
            Some(c) => in_force(&c),
            None if missed && gave_up => match &self.last_command {
                Some(c) => in_force(c),
                None => return Next::Drop,
            },
            None if self.closed => return Next::Drop,
            None => return Next::Wait,
        };
        let mut r = record(k, &s, &c, n.applied_prev);
        r.measured = self.measurements.get(&k).map(|m| m.measured);
        // A command only took part in the chain of its own frame: between controller
        // frames the actuator did not wait for it.
        let own = received.filter(|_| ck == k);
        let miss = missed.then(|| {
            let m = attribute(
                k,
                &s,
                self.measurements.get(&k),
                own.as_ref(),
                late.as_ref(),
                self.budget_ns,
                self.remote,
            );
            self.queued_behind(m)
        });
        self.last_command = Some(c);
        self.states.remove(&k);
        self.release_command(k);
        drop_through(&mut self.measurements, k);
        drop_through(&mut self.surfaces, k);
        self.next += 1;
        let published_ns = s.header.publish_ns;
        Next::Frame(
            Rebuilt {
                record: r,
                published_ns,
            },
            miss,
        )
    }

    /// A miss right after a missed frame whose own chain took less than half the budget
    /// everywhere was not made by this frame: its positions queued behind the previous
    /// frame's late ones. It takes that frame's cause, saying so. Positions that never came,
    /// with none after them either, queued behind nothing: the chain stopped, and that is
    /// the miss's own cause whatever ended the frame before it.
    fn queued_behind(&mut self, mut m: Miss) -> Miss {
        let chain_stopped = m.cause == MissCause::NoPositions
            && self.surfaces.range(m.frame + 1..).next().is_none();
        let own_max = m
            .hops_ns
            .iter()
            .chain(&m.compute_ns)
            .flatten()
            .copied()
            .chain([m.wake_late_ns])
            .max()
            .unwrap_or(0);
        if let Some(prev) = &self.last_miss
            && prev.frame + 1 == m.frame
            && own_max < self.budget_ns / 2
            && m.cause != MissCause::HopActuatorPlant
            && !chain_stopped
        {
            m.cause = prev.cause;
            m.explanation = if prev.explanation.starts_with("its positions queued") {
                prev.explanation.clone()
            } else {
                format!(
                    "its positions queued behind frame {}'s: {}",
                    prev.frame, prev.explanation
                )
            };
        }
        self.last_miss = Some(m.clone());
        m
    }

    /// Frame `k` cannot be rebuilt (a sample was lost). It can still have missed its
    /// deadline (state k+1 says so): count and explain it like the others.
    fn drop_frame(&mut self, k: u64) {
        let ck = self.command_frame(k);
        if let Some(n) = self.states.get(&(k + 1))
            && n.flags & flags::PREV_MISSED != 0
        {
            let miss = match self.states.get(&k) {
                Some(s) => attribute(
                    k,
                    s,
                    self.measurements.get(&k),
                    self.commands.get(&ck).filter(|_| ck == k),
                    self.surfaces.get(&k),
                    self.budget_ns,
                    self.remote,
                ),
                None => Miss {
                    frame: k,
                    cause: MissCause::SamplesLost,
                    explanation: "the frame's plant state was lost; no timing known".into(),
                    wake_late_ns: 0,
                    hops_ns: [None; 3],
                    compute_ns: [None; 3],
                    published_before_deadline_ns: None,
                },
            };
            self.unrecorded_misses.push(miss);
        }
        self.states.remove(&k);
        self.release_command(k);
        self.dropped += 1;
        self.next += 1;
    }
}

/// What [`Assembler::pop`] can do with the next frame.
// Returned by value and matched at once: boxing the frame would allocate per frame.
#[allow(clippy::large_enum_variant)]
enum Next {
    Frame(Rebuilt, Option<Miss>),
    Wait,
    Drop,
}

/// The frame record of state `s` and command `c` of frame `k`, with the positions the plant
/// applied over it.
pub fn record(k: u64, s: &PlantState, c: &Command, applied: [f64; 4]) -> FrameRecord {
    record_of(k, s, c, applied, c.flags & flags::FRESH != 0)
}

/// [`record`] with the controller's output when `fresh` says, whatever `c`'s flags.
pub(crate) fn record_of(
    k: u64,
    s: &PlantState,
    c: &Command,
    applied: [f64; 4],
    fresh: bool,
) -> FrameRecord {
    FrameRecord {
        frame: k,
        state: s.state,
        command: Control::from_array(c.command),
        surfaces: Control::from_array(applied),
        controller: fresh.then(|| c.output()),
        measured: None,
    }
}

#[cfg(test)]
#[path = "assemble_tests.rs"]
mod tests;
