//! Opening the run's publishers, subscribers and wake-up events. One pub/sub service per
//! topic with a companion event service: a publisher sends then notifies; a subscriber
//! drains, and sleeps on its listener only when there is nothing to read, so no wake-up
//! is lost and nothing busy-polls.

use crate::run::RunDomain;
use crate::samples::{Header, Sample};
use crate::wake::WakeBoard;
use crate::{IpcError, clock, source};
use iceoryx2::node::Node;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::sync::Arc;
use std::time::Duration;

fn port_err(
    port: &'static str,
    service: &'static str,
    e: impl std::error::Error + Send + Sync + 'static,
) -> IpcError {
    IpcError::Port {
        port,
        service,
        source: source(e),
    }
}

fn send_err(
    op: &'static str,
    service: &'static str,
    e: impl std::error::Error + Send + Sync + 'static,
) -> IpcError {
    IpcError::Send {
        op,
        service,
        source: source(e),
    }
}

fn recv_err(
    op: &'static str,
    service: &'static str,
    e: impl std::error::Error + Send + Sync + 'static,
) -> IpcError {
    IpcError::Receive {
        op,
        service,
        source: source(e),
    }
}

/// The topics of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// plant -> sensor: [`crate::PlantState`].
    State,
    /// sensor -> controller: [`crate::Measurement`].
    Measurement,
    /// controller -> actuator: [`crate::Command`].
    Command,
    /// actuator -> plant: [`crate::Surfaces`].
    Surfaces,
    /// launcher -> everyone: [`crate::RunControl`].
    Control,
    /// every process -> launcher and recorder, once per simulated second: [`crate::ProcessStats`].
    Stats,
    /// plant host's link -> launcher and recorder, per command that crossed the link:
    /// [`crate::LinkTiming`] (runs with the controller on another host only).
    Link,
    /// `hil sim` -> recorder: [`crate::SimFrames`], batches of frames to record.
    SimFrames,
    /// Transport benchmark, ping direction.
    BenchPing,
    /// Transport benchmark, pong direction.
    BenchPong,
}

impl Topic {
    /// The frame chain's topics, in chain order: stage [`frame::Process::CHAIN`]`[i]`
    /// publishes `CHAIN[i]` (per-topic arrays of the launcher and the monitor are in this
    /// order).
    pub const CHAIN: [Topic; 4] = [
        Topic::State,
        Topic::Measurement,
        Topic::Command,
        Topic::Surfaces,
    ];

    /// Short name, as in per-topic counts and messages: `state`, `measurement`, ...
    pub fn name(self) -> &'static str {
        match self {
            Topic::State => "state",
            Topic::Measurement => "measurement",
            Topic::Command => "command",
            Topic::Surfaces => "surfaces",
            Topic::Control => "control",
            Topic::Stats => "stats",
            Topic::Link => "link",
            Topic::SimFrames => "sim_frames",
            Topic::BenchPing => "bench_ping",
            Topic::BenchPong => "bench_pong",
        }
    }

    /// The chain topic stage `p` publishes (`None` off the chain: the recorder, the link).
    pub fn output_of(p: frame::Process) -> Option<Topic> {
        Self::CHAIN.get(p.index()).copied()
    }

    /// The chain topic stage `p` reads: its predecessor's output.
    pub fn input_of(p: frame::Process) -> Option<Topic> {
        let i = p.index();
        (i < 4).then(|| Self::CHAIN[(i + 3) % 4])
    }

    /// The chain stage that publishes this topic.
    pub fn publisher(self) -> Option<frame::Process> {
        let i = Self::CHAIN.iter().position(|t| *t == self)?;
        frame::Process::from_index(i)
    }

    /// The chain stage that reads this topic.
    pub fn reader(self) -> Option<frame::Process> {
        let i = Self::CHAIN.iter().position(|t| *t == self)?;
        frame::Process::from_index((i + 1) % 4)
    }

    /// Service name of the topic (the run's root path and prefix isolate runs).
    pub fn service(self) -> &'static str {
        match self {
            Topic::State => "hil/state",
            Topic::Measurement => "hil/measurement",
            Topic::Command => "hil/command",
            Topic::Surfaces => "hil/surfaces",
            Topic::Control => "hil/control",
            Topic::Stats => "hil/stats",
            Topic::Link => "hil/link",
            Topic::SimFrames => "hil/sim_frames",
            Topic::BenchPing => "hil/bench/ping",
            Topic::BenchPong => "hil/bench/pong",
        }
    }

    /// Largest subscriber queue of the topic: [`qos::MAX_BUFFER`], but for the 30 KB
    /// batches of [`crate::SimFrames`] (a publisher's data segment holds every queue).
    pub fn max_buffer(self) -> usize {
        match self {
            Topic::SimFrames => crate::SimFrames::BUFFER,
            _ => qos::MAX_BUFFER,
        }
    }

    /// The topic's slot in the run's futex page: its place in the declaration.
    fn index(self) -> usize {
        self as usize
    }

    /// Service name of the companion event.
    pub fn event(self) -> &'static str {
        match self {
            Topic::State => "hil/state/evt",
            Topic::Measurement => "hil/measurement/evt",
            Topic::Command => "hil/command/evt",
            Topic::Surfaces => "hil/surfaces/evt",
            Topic::Control => "hil/control/evt",
            Topic::Stats => "hil/stats/evt",
            Topic::Link => "hil/link/evt",
            Topic::SimFrames => "hil/sim_frames/evt",
            Topic::BenchPing => "hil/bench/ping/evt",
            Topic::BenchPong => "hil/bench/pong/evt",
        }
    }
}

/// Quality of service every process must agree on (iceoryx2 fixes them at creation).
pub mod qos {
    /// Largest subscriber queue: the launcher's and the recorder's, sized so a lockstep
    /// run never waits on them for long and a real-time run rides out a 1 s stall.
    pub const MAX_BUFFER: usize = 2048;
    /// Queue of a process in the frame chain (it consumes every frame at once). Holds a
    /// controller period of positions, which the lockstep actuator publishes ahead, and
    /// twice the samples a lockstep publisher may leave unwoken ([`MAX_UNWOKEN`]).
    pub const CHAIN_BUFFER: usize = 64;
    /// Samples a publisher may send without waking its subscribers ([`crate::Pub::send_deferred`]):
    /// lockstep wakes a stage once per batch, and a subscriber with a queue of
    /// [`CHAIN_BUFFER`] can never fill up while it sleeps (a lossless publisher would wait on
    /// it for ever). Covers a controller period of up to 32 base frames in one wake-up.
    pub const MAX_UNWOKEN: usize = CHAIN_BUFFER / 2;
    /// Subscribers per topic: the next stage, the launcher, the recorder, and spares.
    pub const MAX_SUBSCRIBERS: usize = 6;
    /// Publishers per topic: one owner (the stats topic has one per process).
    pub const MAX_PUBLISHERS: usize = 6;
    /// Nodes per service.
    pub const MAX_NODES: usize = 12;
}

/// Loss policy of the run's topics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// Nothing is dropped: a full queue makes the publisher wait (lockstep).
    Lossless,
    /// A full queue drops its oldest sample; receivers count the gap (real-time).
    DropOldest,
}

/// How receivers learn that a sample arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wakeup {
    /// Publishers notify an event; receivers sleep on it.
    Event,
    /// Nobody notifies; receivers poll (saves a system call per sample).
    Poll,
    /// Publishers count a notify in the run's shared page of futexes and wake only a
    /// subscriber that sleeps; receivers sleep on the futex (see the `wake` module). Every
    /// process of the chain must use it; iceoryx2 listeners outside the chain are still
    /// notified.
    Futex,
}

/// A process's connection to the run: one iceoryx2 node.
pub struct Endpoint {
    node: Node<ipc::Service>,
    domain: RunDomain,
    delivery: Delivery,
    wakeup: Wakeup,
    board: Option<Arc<WakeBoard>>,
}

impl Endpoint {
    /// Join the run's domain as node `name`. Signal handling stays with the caller.
    pub fn open(
        domain: &RunDomain,
        name: &str,
        delivery: Delivery,
        wakeup: Wakeup,
    ) -> Result<Self, IpcError> {
        let node_name = NodeName::new(name).map_err(|e| IpcError::Name {
            what: "node name",
            name: name.to_string(),
            source: source(e),
        })?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(domain.config())
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| IpcError::Node {
                name: name.to_string(),
                source: source(e),
            })?;
        let board = match wakeup {
            Wakeup::Futex => Some(Arc::new(WakeBoard::open(&domain.prefix())?)),
            Wakeup::Event | Wakeup::Poll => None,
        };
        Ok(Self {
            node,
            domain: domain.clone(),
            delivery,
            wakeup,
            board,
        })
    }

    /// The run this endpoint belongs to.
    pub fn domain(&self) -> &RunDomain {
        &self.domain
    }

    fn service<T: Copy + core::fmt::Debug + ZeroCopySend + 'static>(
        &self,
        topic: Topic,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
        IpcError,
    > {
        let name = ServiceName::new(topic.service()).map_err(|e| IpcError::Name {
            what: "service name",
            name: topic.service().to_string(),
            source: source(e),
        })?;
        self.node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .max_publishers(qos::MAX_PUBLISHERS)
            .max_subscribers(qos::MAX_SUBSCRIBERS)
            .max_nodes(qos::MAX_NODES)
            .subscriber_max_buffer_size(topic.max_buffer())
            .subscriber_max_borrowed_samples(2)
            .history_size(0)
            .enable_safe_overflow(self.delivery == Delivery::DropOldest)
            .open_or_create()
            .map_err(|e| IpcError::Service {
                service: topic.service(),
                source: source(e),
            })
    }

    fn event(
        &self,
        topic: Topic,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, IpcError> {
        let name = ServiceName::new(topic.event()).map_err(|e| IpcError::Name {
            what: "event name",
            name: topic.event().to_string(),
            source: source(e),
        })?;
        self.node
            .service_builder(&name)
            .event()
            .max_nodes(qos::MAX_NODES)
            .max_listeners(qos::MAX_SUBSCRIBERS)
            .max_notifiers(qos::MAX_PUBLISHERS)
            .open_or_create()
            .map_err(|e| IpcError::Service {
                service: topic.event(),
                source: source(e),
            })
    }

    /// A publisher of `T` on `topic`, with its notifier.
    pub fn publisher<T: Copy + core::fmt::Debug + ZeroCopySend + 'static>(
        &self,
        topic: Topic,
    ) -> Result<Pub<T>, IpcError> {
        let svc = self.service::<T>(topic)?;
        let strategy = match self.delivery {
            Delivery::Lossless => BackpressureStrategy::RetryUntilDelivered,
            Delivery::DropOldest => BackpressureStrategy::DiscardData,
        };
        let publisher = svc
            .publisher_builder()
            .backpressure_strategy(strategy)
            .create()
            .map_err(|e| port_err("publisher", topic.service(), e))?;
        let notifier = self
            .event(topic)?
            .notifier_builder()
            .create()
            .map_err(|e| port_err("notifier", topic.event(), e))?;
        Ok(Pub {
            publisher,
            notifier: (self.wakeup != Wakeup::Poll).then_some(notifier),
            board: self.board.clone().map(|b| (b, topic.index())),
            unwoken: std::cell::Cell::new(0),
            run_id: self.domain.run_id().get(),
            topic,
            counts: Box::new(move || {
                let d = svc.dynamic_config();
                (d.number_of_publishers(), d.number_of_subscribers())
            }),
        })
    }

    /// A subscriber of `T` on `topic` with a queue of `buffer` samples, with its listener.
    pub fn subscriber<T: Copy + core::fmt::Debug + ZeroCopySend + 'static>(
        &self,
        topic: Topic,
        buffer: usize,
    ) -> Result<Sub<T>, IpcError> {
        self.subscriber_with(topic, buffer, self.wakeup != Wakeup::Poll)
    }

    /// A subscriber without a listener: publishers do not wake it, it polls at its own
    /// pace (the launcher and the recorder, which batch many frames per wake-up).
    pub fn polling_subscriber<T: Copy + core::fmt::Debug + ZeroCopySend + 'static>(
        &self,
        topic: Topic,
        buffer: usize,
    ) -> Result<Sub<T>, IpcError> {
        self.subscriber_with(topic, buffer, false)
    }

    fn subscriber_with<T: Copy + core::fmt::Debug + ZeroCopySend + 'static>(
        &self,
        topic: Topic,
        buffer: usize,
        wakeups: bool,
    ) -> Result<Sub<T>, IpcError> {
        let svc = self.service::<T>(topic)?;
        let subscriber = svc
            .subscriber_builder()
            .buffer_size(buffer.min(topic.max_buffer()))
            .create()
            .map_err(|e| port_err("subscriber", topic.service(), e))?;
        let listener = if wakeups && self.wakeup == Wakeup::Event {
            Some(
                self.event(topic)?
                    .listener_builder()
                    .create()
                    .map_err(|e| port_err("listener", topic.event(), e))?,
            )
        } else {
            None
        };
        Ok(Sub {
            subscriber,
            listener,
            board: if wakeups {
                self.board.clone().map(|b| (b, topic.index()))
            } else {
                None
            },
            topic,
            counts: Box::new(move || {
                let d = svc.dynamic_config();
                (d.number_of_publishers(), d.number_of_subscribers())
            }),
        })
    }
}

/// Publisher side of a topic.
pub struct Pub<T: Copy + core::fmt::Debug + ZeroCopySend + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Option<Notifier<ipc::Service>>,
    /// The run's futex page and this topic's slot (`Wakeup::Futex`).
    board: Option<(Arc<WakeBoard>, usize)>,
    /// Samples sent since the last wake-up.
    unwoken: std::cell::Cell<usize>,
    run_id: u64,
    topic: Topic,
    counts: Box<dyn Fn() -> (usize, usize)>,
}

impl<T: Copy + core::fmt::Debug + ZeroCopySend + 'static> Pub<T> {
    /// Send a value as it is, then wake the subscribers.
    pub fn send_raw(&self, value: T) -> Result<(), IpcError> {
        self.deliver(value)?;
        self.notify()
    }

    fn deliver(&self, value: T) -> Result<(), IpcError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| send_err("loan", self.topic.service(), e))?;
        sample
            .write_payload(value)
            .send()
            .map_err(|e| send_err("send", self.topic.service(), e))?;
        Ok(())
    }

    fn notify(&self) -> Result<(), IpcError> {
        self.unwoken.set(0);
        if let Some((board, slot)) = &self.board {
            board.notify(*slot)?;
        }
        if let Some(n) = &self.notifier {
            n.notify()
                .map_err(|e| send_err("notify", self.topic.event(), e))?;
        }
        Ok(())
    }

    /// Wake the subscribers if a sample was sent since the last wake-up. A lockstep stage
    /// calls it just before it sleeps on its own input: its subscriber then wakes once per
    /// batch, when there is a batch, instead of once per sample.
    pub fn wake(&self) -> Result<(), IpcError> {
        if self.unwoken.get() > 0 {
            self.notify()?;
        }
        Ok(())
    }

    /// Publishers and subscribers connected to the topic right now.
    pub fn connections(&self) -> (usize, usize) {
        (self.counts)()
    }
}

impl<T: Sample> Pub<T> {
    /// Stamp the header (run id, frame, time, publish time) and send. Returns the publish
    /// time [ns].
    pub fn send(&self, mut value: T, frame: u64, sim_time_s: f64) -> Result<u64, IpcError> {
        let now = self.stamp(&mut value, frame, sim_time_s);
        self.send_raw(value)?;
        Ok(now)
    }

    /// [`Pub::send`] of a large sample from where it lies: copied once, into the shared
    /// memory, and stamped there. Passed by value, a 30 KB batch of `hil sim` frames was
    /// copied twice (a probe on `memcpy`: 939 copies of 30 KB in a case1 run, now 470).
    pub fn send_ref(&self, value: &T, frame: u64, sim_time_s: f64) -> Result<u64, IpcError> {
        let mut sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| send_err("loan", self.topic.service(), e))?
            .write_payload(*value);
        let now = self.stamp(sample.payload_mut(), frame, sim_time_s);
        sample
            .send()
            .map_err(|e| send_err("send", self.topic.service(), e))?;
        self.notify()?;
        Ok(now)
    }

    /// Write the header of a sample published now; returns the publish time [ns].
    fn stamp(&self, value: &mut T, frame: u64, sim_time_s: f64) -> u64 {
        let now = clock::monotonic_ns();
        *value.header_mut() = Header {
            run_id: self.run_id,
            frame,
            sim_time_s,
            publish_ns: now,
        };
        now
    }

    /// [`Pub::send`] without the wake-up: the sample is queued at once, and the subscribers
    /// are woken by the next [`Pub::wake`] (or after [`qos::MAX_UNWOKEN`] samples, so that
    /// no queue of [`qos::CHAIN_BUFFER`] fills while its owner sleeps). Returns the publish
    /// time [ns].
    pub fn send_deferred(
        &self,
        mut value: T,
        frame: u64,
        sim_time_s: f64,
    ) -> Result<u64, IpcError> {
        let now = self.stamp(&mut value, frame, sim_time_s);
        self.deliver(value)?;
        self.unwoken.set(self.unwoken.get() + 1);
        if self.unwoken.get() >= qos::MAX_UNWOKEN {
            self.notify()?;
        }
        Ok(now)
    }
}

/// Subscriber side of a topic.
pub struct Sub<T: Copy + core::fmt::Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Option<Listener<ipc::Service>>,
    /// The run's futex page and this topic's slot (`Wakeup::Futex`).
    board: Option<(Arc<WakeBoard>, usize)>,
    topic: Topic,
    counts: Box<dyn Fn() -> (usize, usize)>,
}

impl<T: Copy + core::fmt::Debug + ZeroCopySend + 'static> Sub<T> {
    /// The next queued sample, copied out (the shared slot is released at once).
    pub fn try_recv(&self) -> Result<Option<T>, IpcError> {
        match self.subscriber.receive() {
            Ok(Some(s)) => Ok(Some(*s)),
            Ok(None) => Ok(None),
            Err(e) => Err(recv_err("receive", self.topic.service(), e)),
        }
    }

    /// Hand the next queued sample to `f` where it lies in the shared memory, without a
    /// copy (for large samples), and release it after; `None` when nothing is queued.
    pub fn try_with<R>(&self, f: impl FnOnce(&T) -> R) -> Result<Option<R>, IpcError> {
        match self.subscriber.receive() {
            Ok(Some(s)) => Ok(Some(f(&s))),
            Ok(None) => Ok(None),
            Err(e) => Err(recv_err("receive", self.topic.service(), e)),
        }
    }

    /// Sleep until a publisher notifies or `timeout` passes. Returns at once if a wake-up is
    /// pending; call [`Sub::try_recv`] first so that a sample already queued is not missed.
    /// A signal (SIGTERM, a debugger, job control) interrupting the sleep is not an error:
    /// the wait returns early and the caller checks its stop flag.
    /// A polling subscriber just sleeps for `timeout`. With [`Wakeup::Futex`] it sleeps on
    /// the topic's futex instead (one system call, none when a sample is already queued).
    ///
    /// The sleep is `ppoll` on the listener's socket, not iceoryx2's `timed_wait`: that one
    /// sets `SO_RCVTIMEO`, which the kernel counts in scheduler ticks (4 ms at 250 Hz, so
    /// an 0.8 ms wait took 4-8 ms) and which treats a timeout under 1 us as "forever"; a
    /// `ppoll` timeout is a high-resolution timer, exact to the timer slack.
    pub fn wait(&self, timeout: Duration) -> Result<(), IpcError> {
        if let Some((board, slot)) = &self.board {
            // Read the count before looking at the queue: a sample sent after this read
            // moves the count, so the futex does not sleep through it.
            let seen = board.seq(*slot);
            let queued = self
                .subscriber
                .has_samples()
                .map_err(|e| recv_err("wait", self.topic.service(), e))?;
            if !queued {
                board.sleep(*slot, seen, timeout)?;
            }
            return Ok(());
        }
        let Some(listener) = &self.listener else {
            std::thread::sleep(timeout);
            return Ok(());
        };
        // SAFETY: the descriptor belongs to the listener, which outlives this call; it is
        // only polled, never closed or read here.
        let fd = unsafe { listener.file_descriptor().native_handle() };
        let mut pfd = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        let ts = libc::timespec {
            tv_sec: libc::time_t::try_from(timeout.as_secs()).unwrap_or(libc::time_t::MAX),
            tv_nsec: timeout.subsec_nanos() as libc::c_long,
        };
        // SAFETY: one valid pollfd, a valid timespec, no signal mask change.
        let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
        if r < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::Interrupted {
                return Ok(());
            }
            return Err(recv_err("wait", self.topic.event(), e));
        }
        if r > 0 {
            // Consume the wake-up so the next wait sleeps again.
            match listener.try_wait(|_| {}) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(recv_err("wait", self.topic.event(), e)),
            }
        }
        Ok(())
    }

    /// Publishers and subscribers connected to the topic right now.
    pub fn connections(&self) -> (usize, usize) {
        (self.counts)()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use frame::Process;

    /// Each chain stage reads what its predecessor publishes, and the recorder and the
    /// link (off the chain) have no topic of it.
    #[test]
    fn the_chain_topics_form_the_ring_of_pipeline_md() {
        for (i, p) in Process::CHAIN.into_iter().enumerate() {
            let out = Topic::output_of(p).unwrap();
            assert_eq!(out, Topic::CHAIN[i]);
            assert_eq!(out.publisher(), Some(p));
            let next = Process::CHAIN[(i + 1) % 4];
            assert_eq!(out.reader(), Some(next));
            assert_eq!(Topic::input_of(next), Some(out));
        }
        assert_eq!(Topic::input_of(Process::Plant), Some(Topic::Surfaces));
        for p in [Process::Recorder, Process::Link] {
            assert_eq!((Topic::output_of(p), Topic::input_of(p)), (None, None));
        }
        assert_eq!(Topic::Stats.publisher(), None);
        let names: Vec<&str> = Topic::CHAIN.iter().map(|t| t.name()).collect();
        assert_eq!(names, ["state", "measurement", "command", "surfaces"]);
    }
}
