//! Watching a run from the launcher: its monitor and control publisher, what it makes of
//! the samples (latency, flight figures, `trajectory.csv`, the miss accounting), and the
//! supervision loop that connects, starts, watches and ends the run.

use crate::children::Children;
use crate::result::{LaunchError, MAX_MISSES_LISTED, RunResult, Status, io_err};
use crate::status_line::StatusLine;
use frame::{Process, Schedule};
use ipc::{
    Command, Endpoint, Measurement, PlantState, ProcessStats, Pub, RunControl, RunDomain, Surfaces,
    Topic, clock,
};
use latency::Latency;
use monitor::{Miss, Monitor, Observer, Rebuilt};
use report::metrics::FlightMetrics;
use rundir::controller_log::ControllerLogWriter;
use rundir::trajectory::TrajectoryWriter;
use scenario::{Mode, Scenario};
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The launcher's side of the run: its monitor and control publisher, and what it makes of
/// the samples (latency, flight figures, `trajectory.csv`, the miss accounting).
pub(crate) struct Watch {
    monitor: Monitor,
    pub(crate) control: Pub<RunControl>,
    schedule: Schedule,
    recording: bool,
    connect_timeout_s: f64,
    watchdog_s: f64,
    /// The controller slot is left to a process of the user's.
    external: bool,
    /// The controller is on another host, behind the link.
    remote: bool,
    attach_timeout_s: f64,
    /// Its node's name, once it attached.
    external_name: Option<String>,
    /// When the launcher last looked for dead peers.
    last_reap: Instant,
    sink: Sink,
}

/// What the monitor's frames and samples go into.
struct Sink {
    realtime: bool,
    /// The controller is on another host (the command comes from the link).
    remote: bool,
    latency: Latency,
    metrics: FlightMetrics,
    csv: Option<TrajectoryWriter<BufWriter<std::fs::File>>>,
    csv_path: PathBuf,
    /// `controller.csv`: every fresh command as it arrives, late or not.
    steps: Option<ControllerLogWriter<BufWriter<std::fs::File>>>,
    steps_path: PathBuf,
    status: StatusLine,
    misses: u64,
    late_discarded: u64,
    miss_causes: BTreeMap<monitor::MissCause, u64>,
    miss_list: Vec<Miss>,
    frames_seen: u64,
    file_errors: Vec<String>,
    /// When the frames started, and when the last one was rebuilt.
    started: Instant,
    wall_time_s: f64,
    /// The newest link timing (its counters are the link's totals).
    link: Option<ipc::LinkTiming>,
    /// What arrived of the link's timing samples (one per controller frame).
    link_seen: monitor::TopicSeen,
    /// Base frames per controller period.
    decimation: u64,
    /// An external controller's commands are checked against these (the channels of
    /// `attach.json`); the built-in law's are not (it clips to the same limits itself).
    command_ranges: Option<[(f64, f64); 4]>,
    /// The first command outside them: frame and what was wrong.
    bad_command: Option<(u64, String)>,
    /// The scenario's filtered reference per controller step: an external run's tracking
    /// is measured against it, not against what the controller reports.
    reference: Option<Vec<[f64; 3]>>,
}

/// What is wrong with `command`, given the allowed `(min, max)` per channel: the first
/// channel that is not finite or out of range.
pub(crate) fn check_command(command: &[f64; 4], ranges: &[(f64, f64); 4]) -> Option<String> {
    (0..4).find_map(|i| {
        let v = command[i];
        let (lo, hi) = ranges[i];
        let name = f16_model::CONTROL_NAMES[i];
        if !v.is_finite() {
            Some(format!("{name} = {v} (must be finite)"))
        } else if v < lo || v > hi {
            Some(format!("{name} = {v} (allowed {lo} ..= {hi})"))
        } else {
            None
        }
    })
}

impl Observer for Sink {
    fn state(&mut self, s: &PlantState) {
        monitor::timing::plant(&mut self.latency, s, self.realtime);
        // The plant's running counts: right even if it never sends its FINAL state.
        self.misses = u64::from(s.misses);
        self.late_discarded = u64::from(s.late_discarded);
    }
    fn measurement(&mut self, m: &Measurement) {
        monitor::timing::sensor(&mut self.latency, m);
    }
    fn command(&mut self, c: &Command) {
        if self.bad_command.is_none()
            && let Some(ranges) = &self.command_ranges
            && let Some(what) = check_command(&c.command, ranges)
        {
            self.bad_command = Some((c.header.frame, what));
        }
        monitor::timing::controller(&mut self.latency, c, self.remote);
        if c.flags & ipc::flags::FRESH != 0
            && let Some(w) = &mut self.steps
            && let Err(e) = w.push(c.header.frame, c.command)
        {
            self.file_errors.push(format!(
                "{}: {e}; the file stops at frame {}",
                self.steps_path.display(),
                c.header.frame
            ));
            self.steps = None;
        }
    }
    fn surfaces(&mut self, s: &Surfaces) {
        monitor::timing::actuator(&mut self.latency, s, self.remote);
    }
    fn link(&mut self, t: &ipc::LinkTiming) {
        monitor::timing::link(&mut self.latency, t);
        self.link = Some(*t);
        self.link_seen.saw(t.header.frame, self.decimation, false);
    }
    fn stats(&mut self, s: &ProcessStats) {
        self.status.update(s);
    }
    fn miss(&mut self, m: &Miss) {
        *self.miss_causes.entry(m.cause).or_insert(0) += 1;
        if self.miss_list.len() < MAX_MISSES_LISTED {
            self.miss_list.push(m.clone());
        }
    }
    fn frame(&mut self, f: &Rebuilt) {
        let mut record = f.record;
        if let (Some(refs), Some(c)) = (&self.reference, &mut record.controller)
            && let Some(r) = refs.get((record.frame / self.decimation.max(1)) as usize)
        {
            c.reference_rad = *r;
        }
        self.metrics.push(&record);
        self.frames_seen += 1;
        self.wall_time_s = self.started.elapsed().as_secs_f64();
        // A file that cannot be written (full disk) stops being written; the run goes on
        // undisturbed and the error is reported at the end.
        if let Some(w) = &mut self.csv
            && let Err(e) = w.push(&record)
        {
            self.file_errors.push(format!(
                "{}: {e}; the file stops at frame {}",
                self.csv_path.display(),
                record.frame
            ));
            self.csv = None;
        }
    }
}

impl Watch {
    pub(crate) fn new(
        scenario: &Scenario,
        dir: &Path,
        endpoint: &Endpoint,
        recording: bool,
    ) -> Result<Self, LaunchError> {
        let trim = scenario.trim()?;
        let schedule = Schedule::of(scenario);
        let external = scenario.pipeline.controller == scenario::ControllerSlot::External;
        let csv_path = dir.join("trajectory.csv");
        let file =
            runtime::files::create_replacing(&csv_path).map_err(io_err("creating", &csv_path))?;
        let csv = TrajectoryWriter::new(
            BufWriter::new(file),
            scenario.base_period_s(),
            trim.slow_state(),
        )
        .map_err(io_err("writing", &csv_path))?;
        let steps_path = dir.join(rundir::controller_log::FILE);
        let file = runtime::files::create_replacing(&steps_path)
            .map_err(io_err("creating", &steps_path))?;
        let steps = ControllerLogWriter::new(BufWriter::new(file), scenario.base_period_s())
            .map_err(io_err("writing", &steps_path))?;
        let log_dir = dir.join("latency");
        let latency = Latency::new(Some((&log_dir, scenario.base_period_s())))
            .map_err(io_err("creating", &log_dir))?;
        Ok(Self {
            monitor: Monitor::open(endpoint, &schedule)?,
            control: endpoint.publisher(Topic::Control)?,
            schedule,
            recording,
            connect_timeout_s: scenario.pipeline.connect_timeout_s,
            watchdog_s: scenario.pipeline.watchdog_s,
            external,
            remote: scenario.pipeline.controller == scenario::ControllerSlot::Remote,
            attach_timeout_s: scenario.pipeline.attach_timeout_s,
            external_name: None,
            last_reap: Instant::now(),
            sink: Sink {
                realtime: scenario.pipeline.mode == Mode::Realtime,
                remote: scenario.pipeline.controller == scenario::ControllerSlot::Remote,
                latency,
                metrics: FlightMetrics::new(scenario, trim.control.throttle),
                csv: Some(csv),
                csv_path,
                steps: Some(steps),
                steps_path,
                status: StatusLine::new(scenario.base_period_s(), scenario.duration_s),
                misses: 0,
                late_discarded: 0,
                miss_causes: BTreeMap::new(),
                miss_list: Vec::new(),
                frames_seen: 0,
                file_errors: Vec::new(),
                started: Instant::now(),
                wall_time_s: 0.0,
                link: None,
                link_seen: monitor::TopicSeen::default(),
                decimation: schedule.decimation,
                command_ranges: external.then_some(f16_model::CONTROL_LIMITS.range),
                bad_command: None,
                reference: external.then(|| {
                    reference::Reference::of_run(scenario, &trim.state)
                        .into_iter()
                        .map(|p| p.filtered_rad)
                        .collect()
                }),
            },
        })
    }

    /// The stage that stopped the chain, when nothing progresses ([`monitor::stall`]): the
    /// stage, its name and why ("its process is stopped (SIGSTOP or a debugger)").
    fn stall(&self, kids: &Children) -> (Process, String, String) {
        let states = kids.chain_states();
        let stall = monitor::stall::stuck_stage(&self.schedule, self.monitor.seen(), &states);
        let why = stall.explain(|p| self.stage_name(p));
        (stall.stage, self.stage_name(stall.stage), why)
    }

    /// A chain stage as the user knows it: the controller slot may be theirs, or the link.
    fn stage_name(&self, p: Process) -> String {
        match p {
            Process::Controller if self.external => match &self.external_name {
                Some(n) => format!("the external controller {n}"),
                None => "the external controller".into(),
            },
            Process::Controller if self.remote => "link-proc (the controller host's link)".into(),
            p => p.binary().into(),
        }
    }

    /// Ports not yet connected, by name. Each chain topic: its publisher, and its next
    /// stage, the launcher and (if any) the recorder as subscribers.
    fn missing_ports(&self) -> Vec<String> {
        let mut missing = Vec::new();
        let want = if self.recording { 3 } else { 2 };
        let name = |p: Process| {
            if p == Process::Controller && self.external {
                "the external controller"
            } else if p == Process::Controller && self.remote {
                "link-proc (for the controller host)"
            } else {
                p.binary()
            }
        };
        let name_of = |p: Option<Process>| p.map_or("?", name);
        for (topic, (p, s)) in Topic::CHAIN.into_iter().zip(self.monitor.connections()) {
            let (publisher, next) = (topic.publisher(), topic.reader());
            if p < 1 {
                missing.push(format!(
                    "{} publisher of {}",
                    name_of(publisher),
                    topic.name()
                ));
            }
            if s < want {
                missing.push(format!(
                    "{} of {want} subscribers of {} ({}, launcher{})",
                    want - s,
                    topic.name(),
                    name_of(next),
                    if self.recording { ", recorder" } else { "" }
                ));
            }
        }
        let (_, subs) = self.control.connections();
        let procs = Process::CHAIN.len() - usize::from(self.external) + usize::from(self.recording);
        if subs < procs {
            missing.push(format!("{} of {procs} control subscribers", procs - subs));
        }
        missing
    }

    pub(crate) fn into_result(
        mut self,
        run_id: ipc::RunId,
        stale_removed: usize,
        end: Ending,
    ) -> RunResult {
        self.sink.status.clear();
        let mut file_errors = std::mem::take(&mut self.sink.file_errors);
        if let Some(w) = self.sink.csv.take()
            && let Err(e) = w.finish()
        {
            file_errors.push(format!("{}: {e}", self.sink.csv_path.display()));
        }
        if let Some(w) = self.sink.steps.take()
            && let Err(e) = w.finish()
        {
            file_errors.push(format!("{}: {e}", self.sink.steps_path.display()));
        }
        let latency_logs = match self.sink.latency.finish_logs() {
            Ok(files) => files,
            Err(e) => {
                file_errors.push(format!("latency log {e}; later intervals are missing"));
                Vec::new()
            }
        };
        let seen = self.monitor.seen();
        let s = self.sink;
        RunResult {
            run_id,
            flight: s.metrics.finish(),
            frames_seen: s.frames_seen,
            frames_dropped: self.monitor.frames_dropped(),
            samples_per_topic: monitor::by_topic_name(seen.iter().map(|t| t.count)),
            topic_gaps: seen.map(|t| t.gaps),
            link_gaps: s.link_seen.gaps,
            wall_time_s: s.wall_time_s,
            status: end.status,
            reason: end.reason,
            exits: BTreeMap::new(),
            reports: BTreeMap::new(),
            misses: s.misses,
            late_discarded: s.late_discarded,
            leftovers: Vec::new(),
            stale_removed,
            latency: s.latency.summary(),
            recorded: self.recording,
            latency_logs,
            miss_causes: s.miss_causes,
            miss_list: s.miss_list,
            file_errors,
            controller_name: self.external_name,
            attach_failed: end.attach_failed,
            chain_core: None,
            idle_spinners: Vec::new(),
            launcher_warnings: Vec::new(),
        }
    }
}

/// Tell every process of the run to START (at `t0_ns`) or STOP.
pub(crate) fn send_control(
    control: &Pub<RunControl>,
    run_id: ipc::RunId,
    command: u32,
    t0_ns: u64,
) {
    let _ = control.send_raw(RunControl {
        run_id: run_id.get(),
        command,
        reserved: 0,
        t0_ns,
    });
}

/// How the supervision ended.
pub(crate) struct Ending {
    status: Status,
    reason: Option<String>,
    /// An external controller never attached.
    attach_failed: bool,
}

impl Ending {
    fn aborted(reason: String) -> Self {
        Self {
            status: Status::Aborted,
            reason: Some(reason),
            attach_failed: false,
        }
    }
}

fn interrupted() -> String {
    format!(
        "interrupted by {}",
        runtime::signals::name(runtime::signals::stop_signal())
    )
}

/// Connect, start, watch. Children are aborted here when the run goes wrong; the caller
/// stops the rest.
pub(crate) fn supervise(w: &mut Watch, kids: &mut Children, domain: &RunDomain) -> Ending {
    if let Err((reason, attach_failed)) = wait_connected(w, kids) {
        kids.abort_all(Duration::from_millis(500));
        return Ending {
            attach_failed,
            ..Ending::aborted(reason)
        };
    }
    if w.external {
        let ours = [
            "plant-proc",
            "sensor-proc",
            "actuator-proc",
            "recorder",
            "hil-launcher",
        ];
        w.external_name = domain
            .alive_node_names()
            .into_iter()
            .find(|n| !ours.contains(&n.as_str()));
    }
    // Every port exists now: shut other users out of the run's shared memory.
    domain.restrict_permissions();
    // Frame 0 a little in the future, so every process is back in its wait when it starts.
    let t0 = clock::monotonic_ns() + 100_000_000;
    send_control(&w.control, domain.run_id(), RunControl::START, t0);
    w.sink.started = Instant::now();
    watch(w, kids, domain)
}

/// Wait until every port is connected, or say why not (and whether it is an external
/// controller that never attached).
fn wait_connected(w: &Watch, kids: &mut Children) -> Result<(), (String, bool)> {
    // The link waits for the controller host itself, up to the attach timeout, and says
    // so more precisely than the launcher could: give it the time to.
    let limit = if w.external {
        w.attach_timeout_s
    } else if w.remote {
        w.attach_timeout_s + w.connect_timeout_s
    } else {
        w.connect_timeout_s
    };
    let connect = Duration::from_secs_f64(limit);
    let started = Instant::now();
    loop {
        let missing = w.missing_ports();
        if missing.is_empty() {
            return Ok(());
        }
        if let Some((name, e)) = kids.check() {
            let detail = kids.detail(name);
            // The link exits 2 when nobody came: the run could not be what was asked.
            let nobody = name == Process::Link && e.exit_code == Some(2);
            return Err((
                format!(
                    "{} {} before the run started{detail}",
                    name.binary(),
                    e.describe()
                ),
                nobody,
            ));
        }
        if runtime::signals::stop_requested() {
            return Err((interrupted(), false));
        }
        if started.elapsed() > connect {
            let external_missing = w.external
                && missing
                    .iter()
                    .all(|m| m.contains("the external controller"));
            let what = if external_missing {
                "no external controller attached"
            } else {
                "not every port connected"
            };
            return Err((
                format!(
                    "{what} within {:.1} s: missing {}",
                    connect.as_secs_f64(),
                    missing.join(", ")
                ),
                external_missing,
            ));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Watch the frames until every topic delivered its FINAL marker, a child dies, the user
/// interrupts, or nothing progresses for the watchdog time. Once the run is over, one more
/// pass takes what is still queued and rebuilds every frame that can be.
fn watch(w: &mut Watch, kids: &mut Children, domain: &RunDomain) -> Ending {
    let mut last_progress = Instant::now();
    let mut frames_before = 0;
    let mut ending: Option<Ending> = None;
    loop {
        let closing = ending.is_some();
        if closing {
            w.monitor.close();
        }
        let got = w.monitor.poll(&mut w.sink).unwrap_or(false);
        let misses = w.monitor.plant_misses().unwrap_or(w.sink.misses);
        w.sink.status.draw(w.monitor.next_frame(), misses);
        if w.sink.frames_seen > frames_before {
            frames_before = w.sink.frames_seen;
            last_progress = Instant::now();
        }
        if let Some(e) = ending {
            return e;
        }
        ending = check_end(w, kids, domain, last_progress);
        if ending.is_none() && !got {
            // Polling: the chain does not wake the monitor; 1 ms batches ~1000 lockstep frames.
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

/// Whether the run is over now, and how.
fn check_end(
    w: &mut Watch,
    kids: &mut Children,
    domain: &RunDomain,
    last_progress: Instant,
) -> Option<Ending> {
    // A bad command first: a run that completed after one still applied it.
    if let Some((k, what)) = &w.sink.bad_command {
        let reason = format!(
            "the external controller{} sent a bad command at frame {k}: {what}",
            w.external_name
                .as_ref()
                .map(|n| format!(" {n}"))
                .unwrap_or_default(),
        );
        kids.abort_all(Duration::from_millis(500));
        return Some(Ending::aborted(reason));
    }
    if w.monitor.all_final() {
        return Some(Ending {
            status: Status::Completed,
            reason: None,
            attach_failed: false,
        });
    }
    if w.external && w.last_reap.elapsed() > Duration::from_millis(100) {
        // Nobody supervises an external controller's process: its node going dead, or its
        // command publisher going away, is how the launcher learns that it left.
        w.last_reap = Instant::now();
        domain.remove_dead_nodes();
        if w.monitor.connections()[2].0 == 0 && !w.monitor.seen()[2].fin {
            // A controller that answered the FINAL marker and left since the last poll is
            // not gone early: its last commands, FINAL among them, are still queued for the
            // monitor (iceoryx2 keeps a departed publisher's undelivered samples), which
            // may be hundreds of frames behind the chain in lockstep. Take them first.
            while w.monitor.poll(&mut w.sink).unwrap_or(false) {}
            if w.monitor.all_final() {
                return Some(Ending {
                    status: Status::Completed,
                    reason: None,
                    attach_failed: false,
                });
            }
        }
        if w.monitor.connections()[2].0 == 0 && !w.monitor.seen()[2].fin {
            let reason = format!(
                "the external controller{} left at frame {} (its command publisher is gone)",
                w.external_name
                    .as_ref()
                    .map(|n| format!(" {n}"))
                    .unwrap_or_default(),
                w.monitor.next_frame()
            );
            kids.abort_all(Duration::from_millis(500));
            return Some(Ending::aborted(reason));
        }
    }
    if let Some((name, e)) = kids.check() {
        let mut what = format!(
            "{} {} at frame {}{}",
            name.binary(),
            e.describe(),
            w.monitor.next_frame(),
            kids.detail(name)
        );
        if e.exit_code == Some(i32::from(runtime::EXIT_PEER_STALLED)) {
            // It gave up on a peer (the real-time plant when the positions stop coming):
            // say which stage stopped the chain, unless that is the one that gave up.
            let (stage, stuck, why) = w.stall(kids);
            if stage != name {
                what.push_str(&format!("; the chain stops at {stuck}: {why}"));
            }
        }
        if name == Process::Recorder {
            // The recording is lost from here on, not the run: the chain goes on and the
            // launcher still writes the summary, trajectory and latency logs.
            w.sink
                .file_errors
                .push(format!("{what}; the recording stops there"));
            runtime::complain!("warning: {what}; the run goes on without recording");
            // Its ports die with it, so a lossless publisher does not wait on them.
            domain.remove_dead_nodes();
            return None;
        }
        kids.abort_all(Duration::from_millis(500));
        return Some(Ending::aborted(what));
    }
    if runtime::signals::stop_requested() {
        kids.abort_all(Duration::from_millis(500));
        return Some(Ending::aborted(interrupted()));
    }
    if last_progress.elapsed() > Duration::from_secs_f64(w.watchdog_s) {
        let (_, stuck, why) = w.stall(kids);
        let reason = format!(
            "no progress for {:.1} s at frame {} (watchdog): {stuck} is not answering: {why}",
            w.watchdog_s,
            w.monitor.next_frame(),
        );
        kids.abort_all(Duration::from_millis(500));
        return Some(Ending::aborted(reason));
    }
    None
}
