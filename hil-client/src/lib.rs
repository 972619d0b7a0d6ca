//! Your controller in the loop of a `hil run --controller external`, from Rust (this
//! crate) or C and C++ (the same crate as `libhil_client.so`, `include/hil_client.h`).
//!
//! ```no_run
//! let s = hil_client::attach("out/case1/lockstep", "my-controller")?;
//! for m in s.measurements() {
//!     let m = m?;
//!     if m.is_final {
//!         break;
//!     }
//!     let mut u = s.trim_control();
//!     u[1] += 4.0 * (m.measured[hil_client::ALPHA] - m.reference_rad[0]).to_degrees();
//!     s.send(m.frame, s.clip(u))?;
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! `attach` waits for the run's `DIR/attach.json` and takes it only while its run is live
//! (its launcher alive, its iceoryx2 domain present): a file an earlier run left in a
//! reused directory is waited past. Every measurement of a controller frame carries the
//! scenario's reference at that frame. [`Session::send`] refuses a command that is not
//! finite or outside a channel's limits, naming the channel: the run would abort on it.
//! The contract (units, limits, signs, the frame protocol) is docs/wire.md.
//!
//! On the real-time path ([`Session::recv`], [`Session::send`]) nothing allocates and
//! nothing blocks longer than the wake-up wait on the measurement topic.

use ipc::{Delivery, Endpoint, Pub, RunDomain, Sub, Topic, Wakeup, clock, flags};
use rundir::attach::{Attach, CommandChannel};
use std::cell::{Cell, RefCell};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

pub mod ffi;

pub use ipc::Command as CommandSample;
/// An error and its sources on one line (`outer: inner: ...`): print errors with it, as
/// the examples do; the messages name the operation and leave the cause to the source.
pub use ipc::chain as error_chain;
pub use rundir::attach::FORMAT;

/// Index of each state in [`Measurement::measured`] (model order, SI-like units of
/// docs/wire.md: ft/s, rad, rad/s, ft, percent).
pub const VT: usize = 0;
/// Angle of attack [rad].
pub const ALPHA: usize = 1;
/// Sideslip [rad].
pub const BETA: usize = 2;
/// Bank angle [rad].
pub const PHI: usize = 3;
/// Pitch angle [rad].
pub const THETA: usize = 4;
/// Heading [rad].
pub const PSI: usize = 5;
/// Roll rate [rad/s].
pub const P: usize = 6;
/// Pitch rate [rad/s].
pub const Q: usize = 7;
/// Yaw rate [rad/s].
pub const R: usize = 8;
/// Altitude [ft].
pub const ALTITUDE: usize = 11;

/// The command channels, in [`Session::send`] order.
pub const COMMAND_NAMES: [&str; 4] = ["throttle", "elevator_deg", "aileron_deg", "rudder_deg"];

/// Why attaching failed.
#[derive(Debug, thiserror::Error)]
pub enum AttachError {
    /// No live run wrote the attach file within the timeout.
    #[error("{path}: {why}")]
    NoRun {
        /// The attach file.
        path: PathBuf,
        /// What was found there last.
        why: String,
    },
    /// The file is of another format version.
    #[error("{path}: format {found:?}, this hil-client reads {FORMAT}")]
    Format {
        /// The attach file.
        path: PathBuf,
        /// Its format.
        found: String,
    },
    /// A topic carries another layout than this client's.
    #[error(
        "the run's {service} carries {run_type} ({run_size} bytes); this hil-client has {ours} ({our_size} bytes): use the matching version"
    )]
    Layout {
        /// The service.
        service: String,
        /// The run's type name.
        run_type: String,
        /// The run's size.
        run_size: usize,
        /// This client's type name.
        ours: String,
        /// This client's size.
        our_size: usize,
    },
    /// The attach file's values cannot be used (a channel table of the wrong length).
    #[error("{path}: {what}")]
    Invalid {
        /// The attach file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// iceoryx2 refused a node or port.
    #[error("attaching to the run")]
    Ipc(#[from] ipc::IpcError),
}

/// Why no measurement came.
#[derive(Debug, thiserror::Error)]
pub enum RecvError {
    /// The run's sensor left before the run's final marker: the run ended or died.
    #[error("the run in {0} is gone (its sensor left)")]
    RunGone(PathBuf),
    /// The transport failed.
    #[error(transparent)]
    Ipc(#[from] ipc::IpcError),
}

/// Why a command was not sent.
#[derive(Debug, thiserror::Error)]
pub enum SendError {
    /// A channel is NaN or infinite.
    #[error("command for frame {frame}: {channel} = {value} is not finite")]
    NonFinite {
        /// The controller frame.
        frame: u64,
        /// The channel's name (`elevator_deg`).
        channel: &'static str,
        /// Its value.
        value: f64,
    },
    /// A channel is outside its limits.
    #[error("command for frame {frame}: {channel} = {value} is outside {min} ..= {max}")]
    OutOfRange {
        /// The controller frame.
        frame: u64,
        /// The channel's name.
        channel: &'static str,
        /// Its value.
        value: f64,
        /// Its smallest value.
        min: f64,
        /// Its largest value.
        max: f64,
    },
    /// The run is over: its final marker was received and forwarded.
    #[error("the run is over (its final marker was forwarded)")]
    Finished,
    /// The transport failed.
    #[error(transparent)]
    Ipc(#[from] ipc::IpcError),
}

/// One measurement of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Base frame index k.
    pub frame: u64,
    /// k times the base period [s].
    pub sim_time_s: f64,
    /// The 13 states as the sensor measured them (model order: [`ALPHA`], [`Q`], ...).
    pub measured: [f64; 13],
    /// The scenario's reference at this controller frame `[alpha, beta, phi]` [rad]: the
    /// built-in command filter's output, what the run measures tracking against (NaN on
    /// the final marker and between controller frames).
    pub reference_rad: [f64; 3],
    /// The scenario's raw commanded `[alpha, beta, phi]` [rad] (its manoeuvre's steps).
    pub command_rad: [f64; 3],
    /// `frame % decimation == 0`: a command is expected for it.
    pub is_controller_frame: bool,
    /// The run's last sample: the session forwarded it and the run is over.
    pub is_final: bool,
    /// The sensor's CLOCK_MONOTONIC publish time [ns].
    pub publish_ns: u64,
    /// This session's receive time, same clock [ns].
    pub recv_ns: u64,
}

/// Pending controller frames (receive times for the hops), by `frame / decimation` modulo
/// this: a controller may hold a few before it answers.
const PENDING: usize = 64;

/// How long the sensor may be gone before the run counts as gone.
const GONE_AFTER: Duration = Duration::from_secs(1);

/// An external controller's connection to one run.
pub struct Session {
    info: Attach,
    dir: PathBuf,
    // Ports before the endpoint: they are dropped first.
    measurements: Sub<ipc::Measurement>,
    commands: Pub<ipc::Command>,
    _endpoint: Endpoint,
    limits: [(f64, f64); 4],
    // Cells: a session is used from one thread, and `for m in s.measurements()` sends
    // while the iterator holds the session.
    pending: RefCell<[(u64, u64, u64); PENDING]>,
    every_frame: Cell<bool>,
    done: Cell<bool>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Session(run {} in {})",
            self.info.run_id,
            self.dir.display()
        )
    }
}

/// Attach to the run writing into `run_dir` as node `name` (its name in the run's
/// summary), waiting up to 30 s for it.
pub fn attach(run_dir: impl AsRef<Path>, name: &str) -> Result<Session, AttachError> {
    attach_with(run_dir, name, Duration::from_secs(30))
}

/// [`attach`] with a timeout.
pub fn attach_with(
    run_dir: impl AsRef<Path>,
    name: &str,
    timeout: Duration,
) -> Result<Session, AttachError> {
    let dir = run_dir.as_ref().to_path_buf();
    let until = Instant::now() + timeout;
    let info = wait_live(&dir.join("attach.json"), until)?;
    Session::open(info, dir, name)
}

fn pid_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    // SAFETY: kill with signal 0 only checks that the process exists.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// Whether the run `info` describes is live now.
pub fn is_live(info: &Attach) -> bool {
    pid_alive(info.launcher_pid) && Path::new(&info.root_path).is_dir()
}

fn wait_live(path: &Path, until: Instant) -> Result<Attach, AttachError> {
    let mut why = "no run to attach to (start `hil run --controller external`)".to_string();
    loop {
        match std::fs::read_to_string(path) {
            Ok(text) => {
                let format = serde_json::from_str::<serde_json::Value>(&text)
                    .ok()
                    .and_then(|v| v.get("format").and_then(|f| f.as_str()).map(String::from));
                match format {
                    Some(f) if f != FORMAT => {
                        return Err(AttachError::Format {
                            path: path.into(),
                            found: f,
                        });
                    }
                    _ => {}
                }
                match serde_json::from_str::<Attach>(&text) {
                    Ok(a) if is_live(&a) => return Ok(a),
                    Ok(a) => {
                        why = format!(
                            "its run is over (launcher {} gone); waiting for a new one",
                            a.launcher_pid
                        )
                    }
                    Err(e) => why = format!("unreadable ({e})"),
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => why = format!("cannot read it ({e})"),
        }
        if Instant::now() > until {
            return Err(AttachError::NoRun {
                path: path.into(),
                why,
            });
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn check_layout(t: &rundir::attach::TopicInfo, topic: Topic) -> Result<(), AttachError> {
    let ours = ipc::layout::layouts()
        .into_iter()
        .find(|l| l.service == Some(topic.service()));
    let (name, size) = ours.map_or(("", 0), |l| (l.type_name, l.size));
    if t.type_name != name || t.size != size || t.service != topic.service() {
        return Err(AttachError::Layout {
            service: t.service.clone(),
            run_type: t.type_name.clone(),
            run_size: t.size,
            ours: name.into(),
            our_size: size,
        });
    }
    Ok(())
}

impl Session {
    fn open(info: Attach, dir: PathBuf, name: &str) -> Result<Self, AttachError> {
        let path = dir.join("attach.json");
        check_layout(&info.measurement, Topic::Measurement)?;
        check_layout(&info.command, Topic::Command)?;
        if info.commands.len() != 4 {
            return Err(AttachError::Invalid {
                path,
                what: format!("{} command channels, expected 4", info.commands.len()),
            });
        }
        let limits = std::array::from_fn(|i| (info.commands[i].min, info.commands[i].max));
        ipc::quiet_logging();
        let domain = RunDomain::from_attach(info.run_id, Path::new(&info.root_path), &info.prefix)?;
        let delivery = match info.delivery.as_str() {
            "lossless" => Delivery::Lossless,
            _ => Delivery::DropOldest,
        };
        let wakeup = match info.wakeup.as_str() {
            "poll" => Wakeup::Poll,
            _ => Wakeup::Event,
        };
        let endpoint = Endpoint::open(&domain, name, delivery, wakeup)?;
        let buffer = info.subscriber_max_buffer_size.min(256);
        let measurements = endpoint.subscriber(Topic::Measurement, buffer)?;
        let commands = endpoint.publisher(Topic::Command)?;
        Ok(Self {
            info,
            dir,
            measurements,
            commands,
            _endpoint: endpoint,
            limits,
            pending: RefCell::new([(u64::MAX, 0, 0); PENDING]),
            every_frame: Cell::new(false),
            done: Cell::new(false),
        })
    }

    /// Everything `attach.json` says about the run.
    pub fn info(&self) -> &Attach {
        &self.info
    }

    /// The trim command `[throttle, elevator_deg, aileron_deg, rudder_deg]`.
    pub fn trim_control(&self) -> [f64; 4] {
        self.info.trim_control
    }

    /// The trim state (13 values, model order).
    pub fn trim_state(&self) -> &[f64] {
        &self.info.trim_state
    }

    /// `(min, max)` of each command channel, in [`COMMAND_NAMES`] order.
    pub fn limits(&self) -> [(f64, f64); 4] {
        self.limits
    }

    /// The command channels: limits, the actuators' rate limits, what a positive value does.
    pub fn channels(&self) -> &[CommandChannel] {
        &self.info.commands
    }

    /// `command` with each channel clipped to its limits.
    pub fn clip(&self, command: [f64; 4]) -> [f64; 4] {
        std::array::from_fn(|i| command[i].clamp(self.limits[i].0, self.limits[i].1))
    }

    /// Place the calling thread as the built-in controller would run in this run (real
    /// time: its core, SCHED_FIFO priority, mlockall, timer slack; `attach.json`'s
    /// `placement`), so that its hops are measured on the same terms. Nothing to do in
    /// lockstep. Each step needs its right (CAP_SYS_NICE, CAP_IPC_LOCK, or root): the
    /// first refused one is the error, naming it; the steps before it stay applied.
    pub fn place_like_builtin(&self) -> std::io::Result<()> {
        let Some(p) = &self.info.placement else {
            return Ok(());
        };
        // SAFETY: prctl with PR_SET_TIMERSLACK takes a value and changes only this thread.
        if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, p.timer_slack_ns as libc::c_ulong) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        if let Some(c) = p.core {
            pin_to_core(c)?;
        }
        if let Some(prio) = p.fifo_priority {
            set_realtime_priority(i32::from(prio))?;
        }
        // SAFETY: mlockall has no memory-safety preconditions.
        if p.lock_memory && unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
            let e = std::io::Error::last_os_error();
            return Err(std::io::Error::new(
                e.kind(),
                format!("mlockall refused ({e}): needs CAP_IPC_LOCK or a memlock limit"),
            ));
        }
        Ok(())
    }

    /// Controller period [s].
    pub fn controller_period_s(&self) -> f64 {
        self.info.controller_period_s
    }

    /// Base frames per controller period.
    pub fn decimation(&self) -> u64 {
        self.info.decimation
    }

    /// The reference at controller frame `frame`: `(filtered, commanded)` `[alpha, beta,
    /// phi]` [rad], or `None` past the run or off a controller frame.
    pub fn reference(&self, frame: u64) -> Option<([f64; 3], [f64; 3])> {
        let d = self.info.decimation.max(1);
        if !frame.is_multiple_of(d) {
            return None;
        }
        let i = (frame / d) as usize;
        let r = &self.info.reference;
        Some((*r.filtered_rad.get(i)?, *r.command_rad.get(i)?))
    }

    /// The measurements as an iterator (of [`Session::recv`]'s results): controller
    /// frames, then the final marker, then the end.
    pub fn measurements(&self) -> Measurements<'_> {
        Measurements(self)
    }

    /// Also yield the measurements of the frames between controller frames.
    pub fn every_frame(&self, on: bool) {
        self.every_frame.set(on);
    }

    /// The next measurement: of a controller frame (every frame with
    /// [`Session::every_frame`]), or the final marker (`is_final`; the session forwards it
    /// and the run is over), then `None`. Waits for it; fails with
    /// [`RecvError::RunGone`] if the run's sensor leaves first.
    pub fn recv(&self) -> Result<Option<Measurement>, RecvError> {
        let mut gone_since: Option<Instant> = None;
        while !self.done.get() {
            while let Some(m) = self.measurements.try_recv()? {
                let recv_ns = clock::monotonic_ns();
                if m.header.run_id != self.info.run_id.get() {
                    continue;
                }
                let frame = m.header.frame;
                let fin = m.flags & flags::FINAL != 0;
                let ctl = !fin && frame.is_multiple_of(self.info.decimation.max(1));
                if fin {
                    self.done.set(true);
                    self.forward_final(frame, m.flags & flags::DIVERGED)?;
                }
                if ctl {
                    let slot = (frame / self.info.decimation.max(1)) as usize % PENDING;
                    self.pending.borrow_mut()[slot] = (frame, m.header.publish_ns, recv_ns);
                }
                if fin || ctl || self.every_frame.get() {
                    let (reference_rad, command_rad) = self
                        .reference(frame)
                        .filter(|_| ctl)
                        .unwrap_or(([f64::NAN; 3], [f64::NAN; 3]));
                    return Ok(Some(Measurement {
                        frame,
                        sim_time_s: m.header.sim_time_s,
                        measured: if fin { [f64::NAN; 13] } else { m.measured },
                        reference_rad,
                        command_rad,
                        is_controller_frame: ctl,
                        is_final: fin,
                        publish_ns: m.header.publish_ns,
                        recv_ns,
                    }));
                }
            }
            if self.measurements.connections().0 == 0 {
                let since = *gone_since.get_or_insert_with(Instant::now);
                if since.elapsed() > GONE_AFTER {
                    return Err(RecvError::RunGone(self.dir.clone()));
                }
            } else {
                gone_since = None;
            }
            self.measurements.wait(Duration::from_millis(100))?;
        }
        Ok(None)
    }

    fn forward_final(&self, frame: u64, diverged: u32) -> Result<(), ipc::IpcError> {
        let c = ipc::Command {
            flags: flags::FINAL | diverged,
            ..ipc::Command::default()
        };
        self.commands
            .send(c, frame, frame as f64 * self.info.base_period_s)?;
        Ok(())
    }

    /// Check `command` against the channels: finite, within limits.
    pub fn check(&self, frame: u64, command: &[f64; 4]) -> Result<(), SendError> {
        check_command(&self.limits, frame, command)
    }

    /// Publish the command `[throttle, elevator_deg, aileron_deg, rudder_deg]` for
    /// controller frame `frame`, after [`Session::check`].
    pub fn send(&self, frame: u64, command: [f64; 4]) -> Result<(), SendError> {
        self.send_with(frame, command, |_| {})
    }

    /// [`Session::send`], with the command sample's telemetry filled by `telemetry` (e.g.
    /// `reference_rad`: the controller's own view, recorded beside the run's reference).
    pub fn send_with(
        &self,
        frame: u64,
        command: [f64; 4],
        telemetry: impl FnOnce(&mut CommandSample),
    ) -> Result<(), SendError> {
        if self.done.get() {
            return Err(SendError::Finished);
        }
        self.check(frame, &command)?;
        let start = clock::monotonic_ns();
        let mut c = ipc::Command::default();
        telemetry(&mut c);
        c.command = command;
        c.flags = flags::FRESH;
        let slot = (frame / self.info.decimation.max(1)) as usize % PENDING;
        let mut pending = self.pending.borrow_mut();
        let (f, publish_ns, recv_ns) = pending[slot];
        if f == frame {
            c.hop_in_ns = recv_ns.saturating_sub(publish_ns);
            c.compute_ns = start.saturating_sub(recv_ns);
            pending[slot].0 = u64::MAX;
        }
        drop(pending);
        self.commands
            .send(c, frame, frame as f64 * self.info.base_period_s)?;
        Ok(())
    }

    /// Send a command sample as it is, unchecked (tests of the run's own checks).
    #[doc(hidden)]
    pub fn send_unchecked(&self, frame: u64, command: [f64; 4]) -> Result<(), SendError> {
        let c = ipc::Command {
            command,
            flags: flags::FRESH,
            ..ipc::Command::default()
        };
        self.commands
            .send(c, frame, frame as f64 * self.info.base_period_s)?;
        Ok(())
    }
}

/// `command` for controller frame `frame` against `(min, max)` per channel: the first
/// channel that is not finite or out of range is the error.
pub fn check_command(
    limits: &[(f64, f64); 4],
    frame: u64,
    command: &[f64; 4],
) -> Result<(), SendError> {
    for i in 0..4 {
        let (v, (min, max)) = (command[i], limits[i]);
        let channel = COMMAND_NAMES[i];
        if !v.is_finite() {
            return Err(SendError::NonFinite {
                frame,
                channel,
                value: v,
            });
        }
        if v < min || v > max {
            return Err(SendError::OutOfRange {
                frame,
                channel,
                value: v,
                min,
                max,
            });
        }
    }
    Ok(())
}

/// [`Session::measurements`]: an iterator over [`Session::recv`] (send from inside the
/// loop: the session is shared).
pub struct Measurements<'a>(&'a Session);

impl Iterator for Measurements<'_> {
    type Item = Result<Measurement, RecvError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.0.recv().transpose()
    }
}

/// Pin the calling thread to CPU `core` (pick one the run's chain does not use: `hil run`
/// prints the chain's core).
pub fn pin_to_core(core: usize) -> std::io::Result<()> {
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET writes within it.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(core, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// Run the calling thread under SCHED_FIFO at `priority` (1-99). Needs root,
/// CAP_SYS_NICE or an rtprio limit (`ulimit -r`); the error says which was refused.
pub fn set_realtime_priority(priority: i32) -> std::io::Result<()> {
    let p = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: sched_setscheduler reads the parameter struct only.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) } != 0 {
        let e = std::io::Error::last_os_error();
        return Err(std::io::Error::new(
            e.kind(),
            format!(
                "SCHED_FIFO {priority} refused ({e}): run as root, give the binary CAP_SYS_NICE, or raise `ulimit -r`"
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: [(f64, f64); 4] = [(0.0, 1.0), (-25.0, 25.0), (-21.5, 21.5), (-30.0, 30.0)];

    /// The first bad channel is named, with its value and range; the limits themselves pass.
    #[test]
    fn a_bad_command_is_refused_naming_its_channel() {
        assert!(check_command(&LIMITS, 10, &[1.0, -25.0, 21.5, 30.0]).is_ok());
        let e = check_command(&LIMITS, 20, &[0.5, f64::NAN, 99.0, 0.0]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "command for frame 20: elevator_deg = NaN is not finite"
        );
        let e = check_command(&LIMITS, 30, &[0.5, 0.0, 22.0, 0.0]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "command for frame 30: aileron_deg = 22 is outside -21.5 ..= 21.5"
        );
        let e = check_command(&LIMITS, 40, &[-0.1, 0.0, 0.0, f64::INFINITY]).unwrap_err();
        assert!(e.to_string().contains("throttle = -0.1"), "{e}");
    }

    /// An attach file whose launcher is gone is not taken: attaching waits, then says so.
    #[test]
    fn a_stale_attach_file_is_waited_past_and_named() {
        let dir = std::env::temp_dir().join(format!("hil-client-stale-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // A pid far above pid_max's default: no such process.
        let text = include_str!("../tests/stale_attach.json");
        std::fs::write(dir.join("attach.json"), text).unwrap();
        let e = attach_with(&dir, "t", Duration::from_millis(100)).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("its run is over (launcher 999999999 gone)"),
            "{msg}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
