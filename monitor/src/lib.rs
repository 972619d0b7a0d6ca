//! Watching a run from outside the frame chain, the same way for the launcher and the
//! recorder: [`Monitor`] drains every topic with polling subscribers (it wakes nobody and
//! waits for nobody), rebuilds each frame with the [`Assembler`], explains every deadline
//! miss ([`Miss`]), and hands everything to an [`Observer`]. [`timing`] turns the samples'
//! timing fields into the run's latency histograms.
#![warn(missing_docs)]

pub mod assemble;
pub mod sim;
pub mod stall;
pub mod timing;

pub use assemble::{Assembler, Miss, MissCause, Rebuilt};
pub use sim::SimPacker;

use frame::Schedule;
use ipc::{
    Command, Endpoint, IpcError, LinkTiming, Measurement, PlantState, ProcessStats, Sample,
    SimFrames, Sub, Surfaces, Topic, flags, qos,
};

/// What a monitor hands on, in arrival order per topic; every method has a default that
/// ignores it.
pub trait Observer {
    /// A plant state (the FINAL one too: it closes the last frame).
    fn state(&mut self, _s: &PlantState) {}
    /// A measurement (not the FINAL marker).
    fn measurement(&mut self, _m: &Measurement) {}
    /// A command (not the FINAL marker).
    fn command(&mut self, _c: &Command) {}
    /// Surface positions (not the FINAL marker).
    fn surfaces(&mut self, _s: &Surfaces) {}
    /// A process's stats.
    fn stats(&mut self, _s: &ProcessStats) {}
    /// The link's timing of a command that crossed it (controller on another host).
    fn link(&mut self, _t: &LinkTiming) {}
    /// A deadline miss, explained (in frame order, before or with its frame).
    fn miss(&mut self, _m: &Miss) {}
    /// A rebuilt frame, in order.
    fn frame(&mut self, _f: &Rebuilt) {}
}

/// What the monitor saw of one topic.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct TopicSeen {
    /// Samples received (the FINAL marker included).
    pub count: u64,
    /// Frame of the newest sample.
    pub latest: Option<u64>,
    /// The FINAL marker arrived.
    pub fin: bool,
    /// Samples missing between consecutive ones (lost on the way to the monitor).
    pub gaps: u64,
}

impl TopicSeen {
    /// One more sample, of `frame`, on a topic that carries one every `step` frames.
    pub fn saw(&mut self, frame: u64, step: u64, fin: bool) {
        self.count += 1;
        if let Some(l) = self.latest
            && frame > l + step
            && !fin
        {
            self.gaps += (frame - l - 1) / step;
        }
        self.latest = Some(frame);
        self.fin |= fin;
    }
}

/// Per-topic figures in chain order ([`Topic::CHAIN`]) keyed by the topics' names, as the
/// reports and `summary.json` write them.
pub fn by_topic_name<T>(
    values: impl IntoIterator<Item = T>,
) -> std::collections::BTreeMap<String, T> {
    Topic::CHAIN
        .iter()
        .zip(values)
        .map(|(t, v)| (t.name().to_string(), v))
        .collect()
}

/// A run watched from outside the chain.
pub struct Monitor {
    state: Sub<PlantState>,
    measurement: Sub<Measurement>,
    command: Sub<Command>,
    surfaces: Sub<Surfaces>,
    stats: Sub<ProcessStats>,
    /// The link's timing, when the controller is on another host.
    link: Option<Sub<LinkTiming>>,
    /// `hil sim`'s batches of frames, when recording a simulation.
    sim: Option<Sub<SimFrames>>,
    rebuilder: Rebuilder,
}

impl Monitor {
    /// Subscribe to every topic of the run (queues of [`qos::MAX_BUFFER`]).
    pub fn open(endpoint: &Endpoint, schedule: &Schedule) -> Result<Self, IpcError> {
        Ok(Self {
            state: endpoint.polling_subscriber(Topic::State, qos::MAX_BUFFER)?,
            measurement: endpoint.polling_subscriber(Topic::Measurement, qos::MAX_BUFFER)?,
            command: endpoint.polling_subscriber(Topic::Command, qos::MAX_BUFFER)?,
            surfaces: endpoint.polling_subscriber(Topic::Surfaces, qos::MAX_BUFFER)?,
            stats: endpoint.polling_subscriber(Topic::Stats, 256)?,
            link: match schedule.controller {
                frame::ControllerSlot::Remote => {
                    Some(endpoint.polling_subscriber(Topic::Link, qos::MAX_BUFFER)?)
                }
                _ => None,
            },
            sim: None,
            rebuilder: Rebuilder::new(schedule),
        })
    }

    /// Publishers and subscribers of each chain topic, in chain order.
    pub fn connections(&self) -> [(usize, usize); 4] {
        [
            self.state.connections(),
            self.measurement.connections(),
            self.command.connections(),
            self.surfaces.connections(),
        ]
    }

    /// Also take `hil sim`'s batches of frames ([`SimFrames`]): each frame in them is
    /// handled as if its samples had come on the chain topics.
    pub fn accept_sim_frames(&mut self, endpoint: &Endpoint) -> Result<(), IpcError> {
        self.sim = Some(endpoint.polling_subscriber(Topic::SimFrames, SimFrames::BUFFER)?);
        Ok(())
    }

    /// Unpack every queued batch of `hil sim` frames; returns whether one came.
    fn drain_sim(&mut self, obs: &mut impl Observer) -> Result<bool, IpcError> {
        let Some(sub) = &self.sim else {
            return Ok(false);
        };
        let mut got = false;
        // Read in place in the shared memory: a batch is 30 KB.
        while sub
            .try_with(|b| self.rebuilder.sim_frames(b, obs))?
            .is_some()
        {
            got = true;
        }
        Ok(got)
    }

    /// Take everything queued, hand it to `obs`, and rebuild the frames that are complete.
    /// Returns whether any sample came.
    pub fn poll(&mut self, obs: &mut impl Observer) -> Result<bool, IpcError> {
        // `hil sim` sends its last batch before the FINAL markers: the batches are taken
        // before and again after the chain topics, so no frame sits behind a FINAL state
        // (the assembler would drop it as lost).
        let mut got = self.drain_sim(obs)?;
        while let Some(x) = self.state.try_recv()? {
            got = true;
            self.rebuilder.state(x, obs);
        }
        while let Some(m) = self.measurement.try_recv()? {
            got = true;
            self.rebuilder.measurement(m, obs);
        }
        while let Some(c) = self.command.try_recv()? {
            got = true;
            self.rebuilder.command(c, obs);
        }
        while let Some(s) = self.surfaces.try_recv()? {
            got = true;
            self.rebuilder.surfaces(s, obs);
        }
        got |= self.drain_sim(obs)?;
        while let Some(st) = self.stats.try_recv()? {
            got = true;
            obs.stats(&st);
        }
        if let Some(link) = &self.link {
            while let Some(t) = link.try_recv()? {
                got = true;
                obs.link(&t);
            }
        }
        self.rebuilder.rebuild(obs);
        Ok(got)
    }

    /// Nothing more will come (the run ended or was stopped): the next [`Monitor::poll`]
    /// rebuilds every frame it can without waiting for samples that will not arrive.
    pub fn close(&mut self) {
        self.rebuilder.close();
    }

    /// Every chain topic's FINAL marker arrived.
    pub fn all_final(&self) -> bool {
        self.rebuilder.all_final()
    }

    /// What arrived per topic, in chain order.
    pub fn seen(&self) -> &[TopicSeen; 4] {
        self.rebuilder.seen()
    }

    /// The next frame to be rebuilt.
    pub fn next_frame(&self) -> u64 {
        self.rebuilder.next_frame()
    }

    /// Frames that could not be rebuilt.
    pub fn frames_dropped(&self) -> u64 {
        self.rebuilder.frames_dropped()
    }

    /// The plant's deadline misses so far, by its own count in the newest state.
    pub fn plant_misses(&self) -> Option<u64> {
        self.rebuilder.plant_misses()
    }
}

/// The monitor without its subscribers: samples in, per-topic counts and rebuilt frames
/// out, to an [`Observer`]. No IPC, so the recorder's path can be measured without a run.
#[derive(Debug)]
pub struct Rebuilder {
    asm: Assembler,
    seen: [TopicSeen; 4],
    command_step: u64,
    /// The last command of `hil sim`'s batches (the one in force).
    sim_command: Option<Command>,
}

impl Rebuilder {
    /// A rebuilder for a run of `schedule`.
    pub fn new(schedule: &Schedule) -> Self {
        Self {
            asm: Assembler::new(schedule),
            seen: Default::default(),
            command_step: schedule.command_step(),
            sim_command: None,
        }
    }

    /// A plant state (the FINAL one too).
    pub fn state(&mut self, x: PlantState, obs: &mut impl Observer) {
        self.seen[0].saw(x.header.frame, 1, is_final(&x));
        obs.state(&x);
        self.asm.push_state(x);
    }

    /// A measurement (the FINAL marker only counts).
    pub fn measurement(&mut self, m: Measurement, obs: &mut impl Observer) {
        self.seen[1].saw(m.header.frame, 1, is_final(&m));
        if !is_final(&m) {
            obs.measurement(&m);
            self.asm.push_measurement(m);
        }
    }

    /// A command (the FINAL marker only counts).
    pub fn command(&mut self, c: Command, obs: &mut impl Observer) {
        self.seen[2].saw(c.header.frame, self.command_step, is_final(&c));
        if !is_final(&c) {
            obs.command(&c);
            self.asm.push_command(c);
        }
    }

    /// Surface positions (the FINAL marker only counts).
    pub fn surfaces(&mut self, s: Surfaces, obs: &mut impl Observer) {
        self.seen[3].saw(s.header.frame, 1, is_final(&s));
        if !is_final(&s) {
            obs.surfaces(&s);
            self.asm.push_surfaces(s);
        }
    }

    /// A batch of `hil sim` frames, each as if its samples had come on the chain topics.
    /// A batch carries each frame whole (state, measurement, command in force, positions),
    /// so while nothing else waits a frame is rebuilt from it at once, without the
    /// assembler's maps (four inserts and removes a frame: half of what unpacking cost).
    pub fn sim_frames(&mut self, b: &SimFrames, obs: &mut impl Observer) {
        for i in 0..(b.count as usize).min(SimFrames::CAPACITY) {
            let (x, m, s) = (&b.states[i], &b.measurements[i], &b.surfaces[i]);
            let k = x.header.frame;
            let fresh = b.has_command[i] != 0;
            if fresh {
                self.sim_command = Some(b.commands[i]);
            }
            let whole = x.flags == 0 && m.flags == 0 && s.flags == 0 && self.asm.idle_at(k);
            // The command in force, by reference: a `Command` is about 500 bytes, and
            // copying it a few times a frame was most of this loop's memory traffic.
            let in_force = self
                .sim_command
                .as_ref()
                .filter(|c| fresh || c.header.frame == self.asm.command_frame(k));
            match in_force {
                Some(c) if whole => {
                    self.seen[0].saw(k, 1, false);
                    self.seen[1].saw(k, 1, false);
                    if fresh {
                        self.seen[2].saw(k, self.command_step, false);
                    }
                    self.seen[3].saw(k, 1, false);
                    obs.state(x);
                    obs.measurement(m);
                    if fresh {
                        obs.command(c);
                    }
                    obs.surfaces(s);
                    let mut record = assemble::record_of(k, x, c, s.positions, fresh);
                    record.measured = Some(m.measured);
                    // The assembler keeps the fresh command (it applies `in_force` where
                    // it holds one): a copy a controller period, not a frame.
                    self.asm.rebuilt_whole(k, fresh.then_some(c));
                    obs.frame(&Rebuilt {
                        record,
                        published_ns: x.header.publish_ns,
                    });
                }
                _ => {
                    // The command of this period came in an earlier batch, rebuilt whole.
                    if let (false, Some(c)) = (fresh, self.sim_command) {
                        self.asm.keep_command(c);
                    }
                    self.state(*x, obs);
                    self.measurement(*m, obs);
                    if fresh {
                        self.command(b.commands[i], obs);
                    }
                    self.surfaces(*s, obs);
                }
            }
        }
    }

    /// Hand every frame that is complete to `obs`, with the misses in frame order.
    pub fn rebuild(&mut self, obs: &mut impl Observer) {
        while let Some((frame, miss)) = self.asm.pop() {
            for m in self.asm.take_unrecorded_misses() {
                obs.miss(&m);
            }
            if let Some(m) = &miss {
                obs.miss(m);
            }
            obs.frame(&frame);
        }
        for m in self.asm.take_unrecorded_misses() {
            obs.miss(&m);
        }
    }

    /// Nothing more will come: [`Rebuilder::rebuild`] no longer waits for samples.
    pub fn close(&mut self) {
        self.asm.close();
    }

    /// Every chain topic's FINAL marker arrived.
    pub fn all_final(&self) -> bool {
        self.seen.iter().all(|t| t.fin)
    }

    /// What arrived per topic, in chain order.
    pub fn seen(&self) -> &[TopicSeen; 4] {
        &self.seen
    }

    /// The next frame to be rebuilt.
    pub fn next_frame(&self) -> u64 {
        self.asm.next_frame()
    }

    /// Frames that could not be rebuilt.
    pub fn frames_dropped(&self) -> u64 {
        self.asm.dropped()
    }

    /// The plant's deadline misses so far, by its own count in the newest state.
    pub fn plant_misses(&self) -> Option<u64> {
        self.asm.latest_state().map(|s| u64::from(s.misses))
    }
}

fn is_final<T: Sample>(s: &T) -> bool {
    s.flags() & flags::FINAL != 0
}
