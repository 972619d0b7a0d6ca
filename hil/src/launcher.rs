//! `hil run`'s engine: start the four processes, wait until every port is connected,
//! start them together, watch them and the frames they publish, and stop them all when the
//! run ends, a child dies, or the user interrupts.
//!
//! The launcher is also the run's monitor (not real time): it subscribes to every topic,
//! rebuilds each frame from the samples, and feeds the same [`FlightMetrics`] and
//! trajectory writer as `hil sim`, so the two modes report the same way.

use crate::metrics::{FlightMetrics, FlightSummary, FrameRecord, TrajectoryWriter};
use controller_proc::ControlOutput;
use f16_model::Control;
use ipc::{
    Command, Delivery, Endpoint, Measurement, PlantState, Pub, RunControl, RunDomain, Sub,
    Surfaces, Topic, clock, flags, qos,
};
use scenario::{Mode, Scenario};
use std::collections::BTreeMap;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The processes of the frame chain, in chain order.
pub const PROCESSES: [&str; 4] = ["plant", "sensor", "controller", "actuator"];

/// How a child ended.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ChildExit {
    /// Exit code, if it exited.
    pub exit_code: Option<i32>,
    /// Signal that killed it, if any.
    pub signal: Option<String>,
    /// The launcher had to stop it (it did not end on its own).
    pub stopped_by_launcher: bool,
}

impl ChildExit {
    fn from_status(s: ExitStatus, stopped: bool) -> Self {
        Self {
            exit_code: s.code(),
            signal: s.signal().map(|n| runtime::signals::name(n).to_string()),
            stopped_by_launcher: stopped,
        }
    }

    fn ok(&self) -> bool {
        self.exit_code == Some(0)
    }

    fn describe(&self) -> String {
        match (&self.signal, self.exit_code) {
            (Some(sig), _) => format!("killed by {sig}"),
            (None, Some(c)) => format!("exited with code {c}"),
            (None, None) => "ended".into(),
        }
    }
}

/// Everything a finished (or aborted) run produced.
pub struct RunResult {
    /// The run's id.
    pub run_id: u64,
    /// Flight figures from the frames the monitor rebuilt.
    pub flight: FlightSummary,
    /// Frames rebuilt by the monitor.
    pub frames_seen: u64,
    /// Frames the monitor could not rebuild (a sample was dropped).
    pub frames_dropped: u64,
    /// Samples received per topic.
    pub samples_per_topic: BTreeMap<&'static str, u64>,
    /// Wall time from START to the last frame [s].
    pub wall_time_s: f64,
    /// "completed" or "aborted".
    pub status: &'static str,
    /// Why it was aborted.
    pub reason: Option<String>,
    /// Exit of each child.
    pub exits: BTreeMap<&'static str, ChildExit>,
    /// Each child's report (`DIR/proc/<name>.json`), when it wrote one.
    pub reports: BTreeMap<&'static str, serde_json::Value>,
    /// The plant diverged: time and reason.
    pub diverged: Option<(f64, String)>,
    /// Deadline misses (plant's count).
    pub misses: u64,
    /// Late positions discarded (plant's count).
    pub late_discarded: u64,
    /// Files of the run left in /dev/shm or iceoryx2's directory after clean-up.
    pub leftovers: Vec<PathBuf>,
    /// Stale runs removed at start.
    pub stale_removed: usize,
    /// Latency percentiles per measurement.
    pub latency: BTreeMap<&'static str, crate::latency::Percentiles>,
}

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// A process binary is missing.
    #[error(
        "cannot find {0} beside the hil executable; build every binary with `cargo build --release`"
    )]
    MissingBinary(String),
    /// Setting up the run failed.
    #[error("{0}")]
    Setup(String),
}

struct Kid {
    name: &'static str,
    child: Child,
    exit: Option<ChildExit>,
    log: PathBuf,
}

fn random_run_id() -> u64 {
    let mut b = [0u8; 8];
    if std::fs::File::open("/dev/urandom")
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut b))
        .is_err()
    {
        let t = clock::monotonic_ns() ^ ((std::process::id() as u64) << 32);
        b = t.to_le_bytes();
    }
    u64::from_le_bytes(b) | 1
}

/// Where the process binaries are: beside the running executable.
pub fn binary_dir() -> Result<PathBuf, LaunchError> {
    let exe = std::env::current_exe()
        .map_err(|e| LaunchError::Setup(format!("locating the hil executable: {e}")))?;
    let dir = exe
        .parent()
        .ok_or_else(|| LaunchError::Setup("the hil executable has no directory".into()))?
        .to_owned();
    for p in PROCESSES {
        let bin = dir.join(format!("{p}-proc"));
        if !bin.is_file() {
            return Err(LaunchError::MissingBinary(format!(
                "{p}-proc ({})",
                bin.display()
            )));
        }
    }
    Ok(dir)
}

struct Monitor {
    state: Sub<PlantState>,
    measurement: Sub<Measurement>,
    command: Sub<Command>,
    surfaces: Sub<Surfaces>,
    control: Pub<RunControl>,
}

/// Run the process set for `scenario` (already resolved: mode, duration and overrides
/// applied, `config` written), writing `trajectory.csv` into `dir`.
pub fn launch(
    scenario: &Scenario,
    config: &Path,
    dir: &Path,
    ipc_base: &Path,
) -> Result<RunResult, LaunchError> {
    let setup = |e: String| LaunchError::Setup(e);
    let bins = binary_dir()?;
    let stale = ipc::remove_stale_runs(ipc_base);
    let run_id = random_run_id();
    let domain = RunDomain::new(run_id, ipc_base).map_err(|e| setup(e.to_string()))?;
    let lock = domain.lock().map_err(|e| setup(e.to_string()))?;
    let delivery = match scenario.pipeline.mode {
        Mode::Lockstep => Delivery::Lossless,
        Mode::Realtime => Delivery::DropOldest,
    };
    let _ = std::fs::remove_dir_all(dir.join("proc"));
    std::fs::create_dir_all(dir.join("logs"))
        .map_err(|e| setup(format!("creating {}/logs: {e}", dir.display())))?;

    let result = {
        let endpoint = Endpoint::open(&domain, "hil-launcher", delivery, runtime::wakeup(scenario))
            .map_err(|e| setup(e.to_string()))?;
        let mon = Monitor {
            state: endpoint
                .polling_subscriber(Topic::State, qos::MAX_BUFFER)
                .map_err(|e| setup(e.to_string()))?,
            measurement: endpoint
                .polling_subscriber(Topic::Measurement, qos::MAX_BUFFER)
                .map_err(|e| setup(e.to_string()))?,
            command: endpoint
                .polling_subscriber(Topic::Command, qos::MAX_BUFFER)
                .map_err(|e| setup(e.to_string()))?,
            surfaces: endpoint
                .polling_subscriber(Topic::Surfaces, qos::MAX_BUFFER)
                .map_err(|e| setup(e.to_string()))?,
            control: endpoint
                .publisher(Topic::Control)
                .map_err(|e| setup(e.to_string()))?,
        };
        let mut kids = Vec::new();
        for name in PROCESSES {
            let log = dir.join("logs").join(format!("{name}-proc.log"));
            let out = std::fs::File::create(&log)
                .map_err(|e| setup(format!("creating {}: {e}", log.display())))?;
            let err = out.try_clone().map_err(|e| setup(e.to_string()))?;
            let child = std::process::Command::new(bins.join(format!("{name}-proc")))
                .arg("--config")
                .arg(config)
                .arg("--run-id")
                .arg(format!("{run_id:016x}"))
                .arg("--out")
                .arg(dir)
                .arg("--ipc-base")
                .arg(ipc_base)
                .stdin(Stdio::null())
                .stdout(out)
                .stderr(err)
                // Own process group: a Ctrl-C reaches the launcher only, which stops the
                // children in order.
                .process_group(0)
                .spawn()
                .map_err(|e| setup(format!("starting {name}-proc: {e}")))?;
            kids.push(Kid {
                name,
                child,
                exit: None,
                log,
            });
        }
        let r = supervise(scenario, &mon, &mut kids, dir, stale.runs.len(), run_id);
        // Whatever happened, no child outlives the run.
        stop_all(&mon.control, run_id, &mut kids, Duration::from_secs(5));
        r.map(|mut r| {
            for k in &kids {
                if let Some(e) = &k.exit {
                    r.exits.insert(k.name, e.clone());
                }
                let report = dir.join("proc").join(format!("{}.json", k.name));
                if let Ok(text) = std::fs::read_to_string(&report)
                    && let Ok(v) = serde_json::from_str(&text)
                {
                    r.reports.insert(k.name, v);
                }
            }
            if r.status == "completed"
                && let Some((name, e)) = r.exits.iter().find(|(_, e)| !e.ok())
            {
                r.status = "aborted";
                r.reason = Some(format!("{name}-proc {}", e.describe()));
            }
            r
        })
    };
    // Every port of this process is closed here; remove what the run left.
    let mut result = result;
    domain.remove_all();
    drop(lock);
    if let Ok(r) = &mut result {
        r.leftovers = domain.leftovers();
    }
    result
}

fn send_control(control: &Pub<RunControl>, run_id: u64, command: u32, t0_ns: u64) {
    let _ = control.send_raw(RunControl {
        run_id,
        command,
        reserved: 0,
        t0_ns,
    });
}

/// SIGTERM whoever is still running, then SIGKILL after `grace`, and reap everyone.
fn stop_all(control: &Pub<RunControl>, run_id: u64, kids: &mut [Kid], grace: Duration) {
    send_control(control, run_id, RunControl::STOP, 0);
    let until = Instant::now() + grace;
    let mut termed = false;
    loop {
        let mut running = 0;
        for k in kids.iter_mut().filter(|k| k.exit.is_none()) {
            match k.child.try_wait() {
                Ok(Some(s)) => k.exit = Some(ChildExit::from_status(s, termed)),
                _ => running += 1,
            }
        }
        if running == 0 {
            return;
        }
        if !termed && Instant::now() + grace / 2 > until {
            for k in kids.iter().filter(|k| k.exit.is_none()) {
                // SAFETY: signalling our own child by pid.
                unsafe { libc::kill(k.child.id() as i32, libc::SIGTERM) };
            }
            termed = true;
        }
        if Instant::now() > until {
            for k in kids.iter_mut().filter(|k| k.exit.is_none()) {
                let _ = k.child.kill();
                if let Ok(s) = k.child.wait() {
                    k.exit = Some(ChildExit::from_status(s, true));
                }
            }
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Stop every child quickly (an abort): SIGTERM now, SIGKILL after `grace`.
fn abort_all(kids: &mut [Kid], grace: Duration) {
    for k in kids.iter().filter(|k| k.exit.is_none()) {
        // SAFETY: signalling our own child by pid.
        unsafe { libc::kill(k.child.id() as i32, libc::SIGTERM) };
    }
    let until = Instant::now() + grace;
    while Instant::now() < until && kids.iter().any(|k| k.exit.is_none()) {
        for k in kids.iter_mut().filter(|k| k.exit.is_none()) {
            if let Ok(Some(s)) = k.child.try_wait() {
                k.exit = Some(ChildExit::from_status(s, true));
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    for k in kids.iter_mut().filter(|k| k.exit.is_none()) {
        let _ = k.child.kill();
        if let Ok(s) = k.child.wait() {
            k.exit = Some(ChildExit::from_status(s, true));
        }
    }
}

/// The first child that ended on its own, with how.
fn check_children(kids: &mut [Kid]) -> Option<(&'static str, ChildExit)> {
    for k in kids.iter_mut().filter(|k| k.exit.is_none()) {
        if let Ok(Some(s)) = k.child.try_wait() {
            let e = ChildExit::from_status(s, false);
            k.exit = Some(e.clone());
            return Some((k.name, e));
        }
    }
    None
}

fn last_log_line(kids: &[Kid], name: &str) -> Option<String> {
    let k = kids.iter().find(|k| k.name == name)?;
    let text = std::fs::read_to_string(&k.log).ok()?;
    text.lines()
        .rev()
        .find(|l| l.starts_with("error:"))
        .map(|l| l.trim_start_matches("error: ").to_string())
}

/// Frames rebuilt from the topics, in order.
struct Assembler {
    states: BTreeMap<u64, PlantState>,
    commands: BTreeMap<u64, Command>,
    next: u64,
    dropped: u64,
}

impl Assembler {
    /// The next complete frame: state k, state k+1 (its `applied_prev` are frame k's
    /// positions) and command k. Topics arrive in order, so a piece is lost for good once
    /// a newer sample of its topic is here; that frame is then counted as dropped.
    fn pop(&mut self) -> Option<FrameRecord> {
        loop {
            let k = self.next;
            if let (Some(s), Some(c), Some(n)) = (
                self.states.get(&k),
                self.commands.get(&k),
                self.states.get(&(k + 1)),
            ) {
                let r = record(k, s, c, n.applied_prev);
                self.states.remove(&k);
                self.commands.remove(&k);
                self.next += 1;
                return Some(r);
            }
            let state_lost =
                !self.states.contains_key(&k) && self.states.range(k + 1..).next().is_some();
            let next_lost =
                !self.states.contains_key(&(k + 1)) && self.states.range(k + 2..).next().is_some();
            let command_lost =
                !self.commands.contains_key(&k) && self.commands.range(k + 1..).next().is_some();
            if !(state_lost || next_lost || command_lost) {
                return None;
            }
            self.states.remove(&k);
            self.commands.remove(&k);
            self.dropped += 1;
            self.next += 1;
        }
    }
}

fn record(k: u64, s: &PlantState, c: &Command, applied: [f64; 4]) -> FrameRecord {
    let controller = (c.flags & flags::FRESH != 0).then(|| ControlOutput {
        command: Control::from_array(c.command),
        reference_rad: c.reference_rad,
        virtual_rates_rad_s: c.virtual_rates_rad_s,
        nn1_output: c.nn1_output,
        nn2_output: c.nn2_output,
        eps1: c.eps1,
        eps2: c.eps2,
        nn_norms: c.nn_norms,
        condition: c.condition,
        held: c.flags & flags::HELD != 0,
        saturated: [0, 1, 2].map(|i| c.saturated & (1 << i) != 0),
    });
    FrameRecord {
        frame: k,
        state: s.state,
        command: Control::from_array(c.command),
        surfaces: Control::from_array(applied),
        controller,
    }
}

fn supervise(
    scenario: &Scenario,
    mon: &Monitor,
    kids: &mut [Kid],
    dir: &Path,
    stale_removed: usize,
    run_id: u64,
) -> Result<RunResult, LaunchError> {
    let trim = scenario
        .trim()
        .map_err(|e| LaunchError::Setup(format!("initial trim: {e}")))?;
    let mut metrics = FlightMetrics::new(scenario, trim.control.throttle);
    let csv_path = dir.join("trajectory.csv");
    let csv = std::fs::File::create(&csv_path)
        .map_err(|e| LaunchError::Setup(format!("creating {}: {e}", csv_path.display())))?;
    let r0 = [
        trim.state[f16_model::idx::ALPHA_RAD],
        trim.state[f16_model::idx::BETA_RAD],
        trim.state[f16_model::idx::PHI_RAD],
    ];
    let mut csv = TrajectoryWriter::new(std::io::BufWriter::new(csv), scenario.base_period_s(), r0)
        .map_err(|e| LaunchError::Setup(format!("writing {}: {e}", csv_path.display())))?;

    let mut result = RunResult {
        run_id,
        flight: FlightMetrics::new(scenario, trim.control.throttle).finish(),
        frames_seen: 0,
        frames_dropped: 0,
        samples_per_topic: BTreeMap::new(),
        wall_time_s: 0.0,
        status: "completed",
        reason: None,
        exits: BTreeMap::new(),
        reports: BTreeMap::new(),
        diverged: None,
        misses: 0,
        late_discarded: 0,
        leftovers: Vec::new(),
        stale_removed,
        latency: BTreeMap::new(),
    };
    let mut latency = crate::latency::Latency::new(scenario.pipeline.mode == Mode::Realtime);
    let abort = |kids: &mut [Kid], result: &mut RunResult, reason: String| {
        abort_all(kids, Duration::from_millis(500));
        result.status = "aborted";
        result.reason = Some(reason);
    };

    // 1. Every port connected.
    let connect = Duration::from_secs_f64(scenario.pipeline.connect_timeout_s);
    let started = Instant::now();
    loop {
        let missing = mon.missing_ports();
        if missing.is_empty() {
            break;
        }
        if let Some((name, e)) = check_children(kids) {
            let detail = last_log_line(kids, name)
                .map(|l| format!(": {l}"))
                .unwrap_or_default();
            abort(
                kids,
                &mut result,
                format!(
                    "{name}-proc {} before the run started{detail}",
                    e.describe()
                ),
            );
            return Ok(result);
        }
        if runtime::signals::stop_requested() {
            abort(
                kids,
                &mut result,
                format!(
                    "interrupted by {}",
                    runtime::signals::name(runtime::signals::stop_signal())
                ),
            );
            return Ok(result);
        }
        if started.elapsed() > connect {
            abort(
                kids,
                &mut result,
                format!(
                    "not every port connected within {:.1} s: missing {}",
                    connect.as_secs_f64(),
                    missing.join(", ")
                ),
            );
            return Ok(result);
        }
        std::thread::sleep(Duration::from_millis(2));
    }

    // 2. Start together (real time: frame 0 a little in the future).
    let t0 = clock::monotonic_ns() + 20_000_000;
    send_control(&mon.control, run_id, RunControl::START, t0);
    let start = Instant::now();

    // 3. Watch.
    let mut asm = Assembler {
        states: BTreeMap::new(),
        commands: BTreeMap::new(),
        next: 0,
        dropped: 0,
    };
    let mut finals = [false; 4];
    let mut counts = [0u64; 4];
    let mut last_progress = Instant::now();
    let mut latest = [None::<u64>; 4];
    let watchdog = Duration::from_secs_f64(scenario.pipeline.watchdog_s);
    let io_err =
        |e: std::io::Error| LaunchError::Setup(format!("writing {}: {e}", csv_path.display()));
    loop {
        let mut got_any = false;
        while let Some(s) = mon.state.try_recv().ok().flatten() {
            got_any = true;
            counts[0] += 1;
            latest[0] = Some(s.header.frame);
            latency.plant(&s);
            if s.flags & flags::FINAL != 0 {
                finals[0] = true;
                result.misses = u64::from(s.misses);
                result.late_discarded = u64::from(s.late_discarded);
            }
            asm.states.insert(s.header.frame, s);
        }
        while let Some(m) = mon.measurement.try_recv().ok().flatten() {
            got_any = true;
            counts[1] += 1;
            latest[1] = Some(m.header.frame);
            if m.flags & flags::FINAL != 0 {
                finals[1] = true;
            } else {
                latency.sensor(&m);
            }
        }
        while let Some(c) = mon.command.try_recv().ok().flatten() {
            got_any = true;
            counts[2] += 1;
            latest[2] = Some(c.header.frame);
            if c.flags & flags::FINAL != 0 {
                finals[2] = true;
            } else {
                latency.controller(&c);
                asm.commands.insert(c.header.frame, c);
            }
        }
        while let Some(s) = mon.surfaces.try_recv().ok().flatten() {
            got_any = true;
            counts[3] += 1;
            latest[3] = Some(s.header.frame);
            if s.flags & flags::FINAL != 0 {
                finals[3] = true;
            } else {
                latency.actuator(&s);
            }
        }
        while let Some(r) = asm.pop() {
            metrics.push(&r);
            csv.push(&r).map_err(io_err)?;
            result.frames_seen += 1;
            last_progress = Instant::now();
            result.wall_time_s = start.elapsed().as_secs_f64();
        }
        if finals.iter().all(|f| *f) {
            break;
        }
        if let Some((name, e)) = check_children(kids) {
            let detail = last_log_line(kids, name)
                .map(|l| format!(": {l}"))
                .unwrap_or_default();
            abort(
                kids,
                &mut result,
                format!("{name}-proc {} at frame {}{detail}", e.describe(), asm.next),
            );
            break;
        }
        if runtime::signals::stop_requested() {
            abort(
                kids,
                &mut result,
                format!(
                    "interrupted by {}",
                    runtime::signals::name(runtime::signals::stop_signal())
                ),
            );
            break;
        }
        if scenario.pipeline.mode == Mode::Lockstep && last_progress.elapsed() > watchdog {
            let names = ["plant", "sensor", "controller", "actuator"];
            let stuck = (0..4)
                .min_by_key(|&i| latest[i].map_or(0, |f| f + 1))
                .map_or("plant", |i| names[(i + 1) % 4]);
            abort(
                kids,
                &mut result,
                format!(
                    "no progress for {:.1} s at frame {} (watchdog): {stuck}-proc is not answering",
                    watchdog.as_secs_f64(),
                    asm.next
                ),
            );
            break;
        }
        if !got_any {
            // Polling: the chain does not wake the monitor; 1 ms batches ~1000 lockstep frames.
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    csv.finish().map_err(io_err)?;
    let names = ["state", "measurement", "command", "surfaces"];
    for (n, c) in names.iter().zip(counts) {
        result.samples_per_topic.insert(n, c);
    }
    result.frames_dropped = asm.dropped;
    result.latency = latency.summary();
    result.flight = metrics.finish();
    Ok(result)
}

impl Monitor {
    /// Ports not yet connected, by name.
    fn missing_ports(&self) -> Vec<String> {
        let mut missing = Vec::new();
        let check = |missing: &mut Vec<String>,
                     topic: &str,
                     (p, s): (usize, usize),
                     publisher: &str,
                     subscriber: &str| {
            if p < 1 {
                missing.push(format!("{publisher} publisher of {topic}"));
            }
            if s < 2 {
                missing.push(format!("{subscriber} subscriber of {topic}"));
            }
        };
        check(
            &mut missing,
            "state",
            self.state.connections(),
            "plant-proc",
            "sensor-proc",
        );
        check(
            &mut missing,
            "measurement",
            self.measurement.connections(),
            "sensor-proc",
            "controller-proc",
        );
        check(
            &mut missing,
            "command",
            self.command.connections(),
            "controller-proc",
            "actuator-proc",
        );
        check(
            &mut missing,
            "surfaces",
            self.surfaces.connections(),
            "actuator-proc",
            "plant-proc",
        );
        let (_, subs) = self.control.connections();
        if subs < PROCESSES.len() {
            missing.push(format!(
                "{} of 4 control subscribers",
                PROCESSES.len() - subs
            ));
        }
        missing
    }
}
