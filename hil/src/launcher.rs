//! `hil run`'s engine: start the four processes, wait until every port is connected,
//! start them together, watch them and the frames they publish, and stop them all when the
//! run ends, a child dies, or the user interrupts.
//!
//! The launcher is also the run's monitor (not real time): it subscribes to every topic,
//! rebuilds each frame from the samples, and feeds the same [`FlightMetrics`] and
//! trajectory writer as `hil sim`, so the two modes report the same way.

use ipc::{
    Command, Delivery, Endpoint, Measurement, PlantState, Pub, RunControl, RunDomain, Sub,
    Surfaces, Topic, clock, flags, qos,
};
use report::assemble::Assembler;
use report::metrics::{FlightMetrics, FlightSummary, TrajectoryWriter};
use scenario::{Mode, Scenario};
use std::collections::BTreeMap;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The processes of the frame chain, in chain order.
pub const PROCESSES: [&str; 4] = ["plant", "sensor", "controller", "actuator"];

/// Where the recorder sends the run (no recorder when all are off).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Recording {
    /// `.rrd` file to write.
    pub file: Option<PathBuf>,
    /// Start a local viewer and stream to it.
    pub spawn: bool,
    /// Stream to a running viewer at this URL.
    pub connect: Option<String>,
}

impl Recording {
    /// Whether a recorder runs at all.
    pub fn enabled(&self) -> bool {
        self.file.is_some() || self.spawn || self.connect.is_some()
    }

    /// The recorder's arguments.
    pub(crate) fn args(&self) -> Vec<std::ffi::OsString> {
        let mut a = Vec::new();
        if let Some(f) = &self.file {
            a.push("--record".into());
            a.push(f.clone().into_os_string());
        }
        if self.spawn {
            a.push("--spawn".into());
        }
        if let Some(u) = &self.connect {
            a.push("--connect".into());
            a.push(u.into());
        }
        a
    }
}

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
    pub(crate) fn from_status(s: ExitStatus, stopped: bool) -> Self {
        Self {
            exit_code: s.code(),
            signal: s.signal().map(|n| runtime::signals::name(n).to_string()),
            stopped_by_launcher: stopped,
        }
    }

    fn ok(&self) -> bool {
        self.exit_code == Some(0)
    }

    /// "killed by SIGKILL", "exited with code 1".
    pub fn describe(&self) -> String {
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
    /// Whether a recorder ran.
    pub recorded: bool,
    /// The interval logs written (`DIR/latency/*.hlog`).
    pub latency_logs: Vec<PathBuf>,
    /// Misses per cause.
    pub miss_causes: BTreeMap<&'static str, u64>,
    /// The first misses, explained.
    pub miss_list: Vec<report::assemble::Miss>,
    /// Output files that could not be written completely.
    pub file_errors: Vec<String>,
}

/// Misses listed one by one in the summary (all are counted by cause).
pub const MAX_MISSES_LISTED: usize = 1000;

/// Time from the plant's publish of a frame to that frame's deadline [ns].
pub fn frame_budget_ns(s: &Scenario) -> u64 {
    ((s.base_period_s() * 1e9) - s.pipeline.plant_budget_us * 1e3).max(0.0) as u64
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

/// A started child process.
pub(crate) struct Kid {
    /// Short name (`plant`, ..., `recorder`).
    name: &'static str,
    pub(crate) child: Child,
    exit: Option<ChildExit>,
    log: PathBuf,
}

/// A fresh random run id (never 0).
pub(crate) fn random_run_id() -> u64 {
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

/// Start process `name` of run `run_id`, its output going to `DIR/logs/<binary>.log`.
pub(crate) fn spawn_child(
    bins: &Path,
    name: &'static str,
    config: &Path,
    dir: &Path,
    ipc_base: &Path,
    run_id: u64,
    extra: &[std::ffi::OsString],
) -> Result<Kid, String> {
    let bin = runtime::binary_name(name);
    let log = dir.join("logs").join(format!("{bin}.log"));
    std::fs::create_dir_all(dir.join("logs"))
        .map_err(|e| format!("creating {}/logs: {e}", dir.display()))?;
    let out =
        std::fs::File::create(&log).map_err(|e| format!("creating {}: {e}", log.display()))?;
    let err = out.try_clone().map_err(|e| e.to_string())?;
    let child = std::process::Command::new(bins.join(&bin))
        .arg("--config")
        .arg(config)
        .arg("--run-id")
        .arg(format!("{run_id:016x}"))
        .arg("--out")
        .arg(dir)
        .arg("--ipc-base")
        .arg(ipc_base)
        .args(extra)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        // Own process group: a Ctrl-C reaches the launcher only, which stops the
        // children in order.
        .process_group(0)
        .spawn()
        .map_err(|e| format!("starting {bin}: {e}"))?;
    Ok(Kid {
        name,
        child,
        exit: None,
        log,
    })
}

impl Kid {
    /// Wait for the child to end by itself for up to `timeout`, then kill it.
    pub(crate) fn finish(&mut self, timeout: Duration) -> ChildExit {
        let until = Instant::now() + timeout;
        loop {
            if let Ok(Some(s)) = self.child.try_wait() {
                return ChildExit::from_status(s, false);
            }
            if Instant::now() > until {
                let _ = self.child.kill();
                return match self.child.wait() {
                    Ok(s) => ChildExit::from_status(s, true),
                    Err(_) => ChildExit {
                        exit_code: None,
                        signal: None,
                        stopped_by_launcher: true,
                    },
                };
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// Where the process binaries are: beside the running executable (the recorder's too), or
/// in `HIL_BIN_DIR` when that is set (a program that embeds the launcher, e.g. a test).
pub fn binary_dir() -> Result<PathBuf, LaunchError> {
    let dir = match std::env::var_os("HIL_BIN_DIR") {
        Some(d) => PathBuf::from(d),
        None => {
            let exe = std::env::current_exe()
                .map_err(|e| LaunchError::Setup(format!("locating the hil executable: {e}")))?;
            exe.parent()
                .ok_or_else(|| LaunchError::Setup("the hil executable has no directory".into()))?
                .to_owned()
        }
    };
    for p in PROCESSES.iter().chain(&["recorder"]) {
        let name = runtime::binary_name(p);
        let bin = dir.join(&name);
        if !bin.is_file() {
            return Err(LaunchError::MissingBinary(format!(
                "{name} ({})",
                bin.display()
            )));
        }
    }
    Ok(dir)
}

struct Monitor {
    stats: Sub<ipc::ProcessStats>,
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
    recording: &Recording,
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
        let ipc_err = |e: ipc::IpcError| setup(e.to_string());
        let mon = Monitor {
            stats: endpoint
                .polling_subscriber(Topic::Stats, 64)
                .map_err(ipc_err)?,
            state: endpoint
                .polling_subscriber(Topic::State, qos::MAX_BUFFER)
                .map_err(ipc_err)?,
            measurement: endpoint
                .polling_subscriber(Topic::Measurement, qos::MAX_BUFFER)
                .map_err(ipc_err)?,
            command: endpoint
                .polling_subscriber(Topic::Command, qos::MAX_BUFFER)
                .map_err(ipc_err)?,
            surfaces: endpoint
                .polling_subscriber(Topic::Surfaces, qos::MAX_BUFFER)
                .map_err(ipc_err)?,
            control: endpoint.publisher(Topic::Control).map_err(ipc_err)?,
        };
        let mut kids = Vec::new();
        let names: Vec<&'static str> = PROCESSES
            .iter()
            .copied()
            .chain(recording.enabled().then_some("recorder"))
            .collect();
        for name in names {
            let extra = if name == "recorder" {
                recording.args()
            } else {
                Vec::new()
            };
            kids.push(
                spawn_child(&bins, name, config, dir, ipc_base, run_id, &extra).map_err(setup)?,
            );
        }
        if scenario.pipeline.mode == Mode::Realtime {
            // The children are started: keep the monitor off the chain's cores.
            let rt = &scenario.pipeline.realtime.cores;
            let taken: Vec<usize> = PROCESSES.iter().filter_map(|p| rt.get(p)).collect();
            if let Some(c) = runtime::sched::free_core(&taken) {
                runtime::sched::pin(c);
            }
        }
        let setup = RunSetup {
            domain: &domain,
            scenario,
            dir,
            stale_removed: stale.runs.len(),
            run_id,
            recording: recording.enabled(),
        };
        let r = supervise(&setup, &mon, &mut kids);
        // Whatever happened, no child outlives the run.
        stop_all(&mon.control, run_id, &mut kids, Duration::from_secs(5));
        r.map(|mut r| {
            for k in &kids {
                if let Some(e) = &k.exit {
                    r.exits.insert(k.name, e.clone());
                }
                let report = dir.join("proc").join(format!("{}.json", k.name));
                match std::fs::read_to_string(&report)
                    .ok()
                    .and_then(|t| serde_json::from_str(&t).ok())
                {
                    Some(v) => {
                        r.reports.insert(k.name, v);
                    }
                    None => r
                        .file_errors
                        .push(format!("{}: missing or unreadable", report.display())),
                }
            }
            if let Some(e) = r
                .exits
                .get("recorder")
                .filter(|e| !e.ok() && !e.stopped_by_launcher)
            {
                let line = format!("recorder {}", e.describe());
                if !r.file_errors.iter().any(|f| f.starts_with(&line)) {
                    let detail = last_log_line(&kids, "recorder")
                        .map(|l| format!(": {l}"))
                        .unwrap_or_default();
                    r.file_errors.push(format!("{line}{detail}"));
                }
            }
            if r.status == "completed"
                && let Some((name, e)) = r.exits.iter().find(|(n, e)| **n != "recorder" && !e.ok())
            {
                r.status = "aborted";
                r.reason = Some(format!("{} {}", runtime::binary_name(name), e.describe()));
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

/// Stop every child quickly (an abort): SIGTERM now, SIGKILL after `grace` (the recorder
/// gets longer, to flush and close its file).
fn abort_all(kids: &mut [Kid], grace: Duration) {
    for k in kids.iter().filter(|k| k.exit.is_none()) {
        // SAFETY: signalling our own child by pid.
        unsafe { libc::kill(k.child.id() as i32, libc::SIGTERM) };
    }
    let start = Instant::now();
    let allowed = |k: &Kid| {
        if k.name == "recorder" {
            grace * 20
        } else {
            grace
        }
    };
    while kids
        .iter()
        .any(|k| k.exit.is_none() && start.elapsed() < allowed(k))
    {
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

/// What `supervise` needs to know about the run it watches.
struct RunSetup<'a> {
    domain: &'a RunDomain,
    scenario: &'a Scenario,
    dir: &'a Path,
    stale_removed: usize,
    run_id: u64,
    recording: bool,
}

fn supervise(
    run: &RunSetup<'_>,
    mon: &Monitor,
    kids: &mut [Kid],
) -> Result<RunResult, LaunchError> {
    let RunSetup {
        domain,
        scenario,
        dir,
        stale_removed,
        run_id,
        recording,
    } = *run;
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
    let mut csv = Some(
        TrajectoryWriter::new(std::io::BufWriter::new(csv), scenario.base_period_s(), r0)
            .map_err(|e| LaunchError::Setup(format!("writing {}: {e}", csv_path.display())))?,
    );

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
        recorded: recording,
        latency_logs: Vec::new(),
        miss_causes: BTreeMap::new(),
        miss_list: Vec::new(),
        file_errors: Vec::new(),
    };
    let log_dir = dir.join("latency");
    let mut latency = crate::latency::Latency::new(
        scenario.pipeline.mode == Mode::Realtime,
        Some((&log_dir, scenario.base_period_s())),
    )
    .map_err(|e| LaunchError::Setup(format!("creating {}: {e}", log_dir.display())))?;
    let abort = |kids: &mut [Kid], result: &mut RunResult, reason: String| {
        abort_all(kids, Duration::from_millis(500));
        result.status = "aborted";
        result.reason = Some(reason);
    };

    // 1. Every port connected.
    let connect = Duration::from_secs_f64(scenario.pipeline.connect_timeout_s);
    let started = Instant::now();
    loop {
        let missing = mon.missing_ports(recording);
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
                    "{} {} before the run started{detail}",
                    runtime::binary_name(name),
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

    // Every port exists now: shut other users out of the run's shared memory.
    domain.restrict_permissions();

    // 2. Start together.
    // Frame 0 a little in the future, so every process is back in its wait when it starts.
    let t0 = clock::monotonic_ns() + 100_000_000;
    send_control(&mon.control, run_id, RunControl::START, t0);
    let start = Instant::now();

    // 3. Watch.
    let mut asm =
        Assembler::new(frame_budget_ns(scenario)).with_command_step(scenario.command_step());
    let mut seen: [TopicSeen; 4] = Default::default();
    let mut last_progress = Instant::now();
    let watchdog = Duration::from_secs_f64(scenario.pipeline.watchdog_s);
    let mut status = StatusLine::new(scenario.base_period_s(), scenario.duration_s);
    // Once the run is over (or aborted), one more pass takes what is still queued and
    // rebuilds every frame that can be, without waiting for samples that will not come.
    let mut closing = false;
    loop {
        let mut got_any = drain(&mon.state, &mut seen[0], true, |s| {
            latency.plant(&s);
            // The plant's running counts: right even if it never sends its FINAL state.
            result.misses = u64::from(s.misses);
            result.late_discarded = u64::from(s.late_discarded);
            // The FINAL state closes the last frame: the assembler gets it too.
            asm.push_state(s);
        });
        got_any |= drain(&mon.measurement, &mut seen[1], false, |m| {
            latency.sensor(&m);
            asm.push_measurement(m);
        });
        got_any |= drain(&mon.command, &mut seen[2], false, |c| {
            latency.controller(&c);
            asm.push_command(c);
        });
        got_any |= drain(&mon.surfaces, &mut seen[3], false, |x| {
            latency.actuator(&x);
            asm.push_surfaces(x);
        });
        while let Some(st) = mon.stats.try_recv().ok().flatten() {
            status.update(&st);
        }
        status.draw(asm.next_frame(), result.misses_so_far(&asm));
        if closing {
            asm.close();
        }
        while let Some((r, miss)) = asm.pop() {
            for m in miss.into_iter().chain(asm.take_unrecorded_misses()) {
                *result.miss_causes.entry(m.cause).or_insert(0) += 1;
                if result.miss_list.len() < MAX_MISSES_LISTED {
                    result.miss_list.push(m);
                }
            }
            metrics.push(&r);
            // A file that cannot be written (full disk) stops being written; the run goes
            // on undisturbed and the error is reported at the end.
            if let Some(w) = &mut csv
                && let Err(e) = w.push(&r)
            {
                result.file_errors.push(format!(
                    "{}: {e}; the file stops at frame {}",
                    csv_path.display(),
                    r.frame
                ));
                csv = None;
            }
            result.frames_seen += 1;
            last_progress = Instant::now();
            result.wall_time_s = start.elapsed().as_secs_f64();
        }
        if closing {
            break;
        }
        if seen.iter().all(|t| t.fin) {
            closing = true;
            continue;
        }
        if let Some((name, e)) = check_children(kids) {
            let detail = last_log_line(kids, name)
                .map(|l| format!(": {l}"))
                .unwrap_or_default();
            let what = format!(
                "{} {} at frame {}{detail}",
                runtime::binary_name(name),
                e.describe(),
                asm.next_frame()
            );
            if name == "recorder" {
                // The recording is lost from here on, not the run: the chain goes on and
                // the launcher still writes the summary, trajectory and latency logs.
                result
                    .file_errors
                    .push(format!("{what}; the recording stops there"));
                runtime::complain!("warning: {what}; the run goes on without recording");
                // Its ports die with it, so a lossless publisher does not wait on them.
                domain.remove_dead_nodes();
            } else {
                abort(kids, &mut result, what);
                closing = true;
                continue;
            }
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
            closing = true;
            continue;
        }
        if last_progress.elapsed() > watchdog {
            // Topic i is published by process i; the first topic that lags is the output
            // of the stage that stopped. A command covers the frames up to the next one.
            let covers = |i: usize| if i == 2 { scenario.command_step() } else { 1 };
            let stuck = (0..4)
                .min_by_key(|&i| seen[i].latest.map_or(0, |f| f + covers(i)))
                .map_or("plant", |i| PROCESSES[i]);
            abort(
                kids,
                &mut result,
                format!(
                    "no progress for {:.1} s at frame {} (watchdog): {stuck}-proc is not answering",
                    watchdog.as_secs_f64(),
                    asm.next_frame()
                ),
            );
            closing = true;
            continue;
        }
        if !got_any {
            // Polling: the chain does not wake the monitor; 1 ms batches ~1000 lockstep frames.
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    status.clear();
    if let Some(w) = csv
        && let Err(e) = w.finish()
    {
        result
            .file_errors
            .push(format!("{}: {e}", csv_path.display()));
    }
    let names = ["state", "measurement", "command", "surfaces"];
    for (n, t) in names.iter().zip(&seen) {
        result.samples_per_topic.insert(n, t.count);
    }
    result.frames_dropped = asm.dropped();
    result.latency = latency.summary();
    match latency.finish_logs() {
        Ok(files) => result.latency_logs = files,
        Err(e) => result
            .file_errors
            .push(format!("latency log {e}; later intervals are missing")),
    }
    result.flight = metrics.finish();
    Ok(result)
}

/// What the monitor saw of one topic.
#[derive(Debug, Default, Clone, Copy)]
struct TopicSeen {
    count: u64,
    latest: Option<u64>,
    fin: bool,
}

/// Take every queued sample of `sub`, noting it in `seen`; `each` gets the samples (the
/// FINAL marker too when `with_final`). Returns whether anything came.
fn drain<T: ipc::Sample>(
    sub: &Sub<T>,
    seen: &mut TopicSeen,
    with_final: bool,
    mut each: impl FnMut(T),
) -> bool {
    let mut got = false;
    while let Some(x) = sub.try_recv().ok().flatten() {
        got = true;
        seen.count += 1;
        seen.latest = Some(x.header().frame);
        let fin = x.flags() & flags::FINAL != 0;
        seen.fin |= fin;
        if !fin || with_final {
            each(x);
        }
    }
    got
}

impl RunResult {
    fn misses_so_far(&self, asm: &Assembler) -> u64 {
        asm.latest_state()
            .map_or(self.misses, |s| u64::from(s.misses))
    }
}

/// The one-line live status on the launcher's terminal, refreshed in place once a second
/// from the processes' stats (only when stdout is a terminal).
struct StatusLine {
    tty: bool,
    dt_s: f64,
    duration_s: f64,
    last: Option<Instant>,
    plant: Option<ipc::ProcessStats>,
    worst_hop_p99: [u64; 4],
    shown: bool,
}

impl StatusLine {
    fn new(dt_s: f64, duration_s: f64) -> Self {
        // SAFETY: isatty on a standard descriptor.
        let tty = unsafe { libc::isatty(1) } == 1;
        Self {
            tty,
            dt_s,
            duration_s,
            last: None,
            plant: None,
            worst_hop_p99: [0; 4],
            shown: false,
        }
    }

    fn update(&mut self, s: &ipc::ProcessStats) {
        if s.process == 0 {
            self.plant = Some(*s);
        }
        for l in s.lines.iter().filter(|l| (l.measurement as usize) < 4) {
            self.worst_hop_p99[l.measurement as usize] = l.p99;
        }
    }

    fn draw(&mut self, frame: u64, misses: u64) {
        if !self.tty
            || self
                .last
                .is_some_and(|t| t.elapsed() < Duration::from_secs(1))
        {
            return;
        }
        self.last = Some(Instant::now());
        let us = |v: u64| v as f64 / 1e3;
        let turn = self
            .plant
            .map(|p| {
                format!(
                    "turnaround p99 {:.0} us max {:.0} us",
                    us(p.lines[0].p99),
                    us(p.lines[0].max)
                )
            })
            .unwrap_or_else(|| "turnaround -".into());
        let hop = self.worst_hop_p99.iter().copied().max().unwrap_or(0);
        let line = format!(
            "t {:.1}/{:.1} s | frame {frame} | {turn} | worst hop p99 {:.0} us | misses {misses}",
            frame as f64 * self.dt_s,
            self.duration_s,
            us(hop)
        );
        runtime::say_inline!("\r{line}\x1b[K");
        let _ = std::io::Write::flush(&mut std::io::stdout());
        self.shown = true;
    }

    fn clear(&mut self) {
        if self.shown {
            runtime::say_inline!("\r\x1b[K");
            let _ = std::io::Write::flush(&mut std::io::stdout());
        }
    }
}

impl Monitor {
    /// Ports not yet connected, by name.
    fn missing_ports(&self, recording: bool) -> Vec<String> {
        let mut missing = Vec::new();
        // Each chain topic: its next stage, the launcher and (if any) the recorder.
        let want = if recording { 3 } else { 2 };
        let mut check = |topic: &str, (p, s): (usize, usize), publisher: &str, next: &str| {
            if p < 1 {
                missing.push(format!("{publisher} publisher of {topic}"));
            }
            if s < want {
                missing.push(format!(
                    "{} of {want} subscribers of {topic} ({next}, launcher{})",
                    want - s,
                    if recording { ", recorder" } else { "" }
                ));
            }
        };
        check(
            "state",
            self.state.connections(),
            "plant-proc",
            "sensor-proc",
        );
        check(
            "measurement",
            self.measurement.connections(),
            "sensor-proc",
            "controller-proc",
        );
        check(
            "command",
            self.command.connections(),
            "controller-proc",
            "actuator-proc",
        );
        check(
            "surfaces",
            self.surfaces.connections(),
            "actuator-proc",
            "plant-proc",
        );
        let (_, subs) = self.control.connections();
        let procs = PROCESSES.len() + usize::from(recording);
        if subs < procs {
            missing.push(format!("{} of {procs} control subscribers", procs - subs));
        }
        missing
    }
}
