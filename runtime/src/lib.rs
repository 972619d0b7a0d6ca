//! What every process of the frame chain needs around its loop, in one place: the common
//! arguments, signal handling that ends the loop cleanly, real-time scheduling set-up,
//! validated inputs ([`Inbox`]), and the report a process leaves for the launcher.
//!
//! A process binary is `runtime::main(Process::Sensor, sensor_proc::process::run)`; the
//! stages downstream of the plant run in [`drive::drive`].
#![warn(missing_docs)]

pub mod drive;
pub mod files;
pub mod hello;
mod inbox;
pub mod report;
pub mod rrd;
pub mod sched;
pub mod signals;
pub mod stats;
pub mod testing;

pub use inbox::{Inbox, InboxCounters, Received, WaitError};

use clap::Parser;
use ipc::{Delivery, Endpoint, RunControl, RunDomain, RunId, Sub, Topic};
pub use report::{Report, ReportStatus, StageReport};
pub use scenario::Process;
use scenario::{Mode, Scenario};
use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Arguments every process binary takes: the launcher builds them with [`Self::to_args`],
/// the process parses them (clap), so both sides are this one type.
#[derive(Debug, Clone, PartialEq, Eq, clap::Args)]
pub struct ProcessArgs {
    /// The run's resolved scenario (`DIR/config.toml`).
    #[arg(long)]
    pub config: PathBuf,
    /// Run id (16 hex digits).
    #[arg(long)]
    pub run_id: RunId,
    /// Output directory of the run; the process writes `proc/<name>.json` there.
    #[arg(long)]
    pub out: PathBuf,
    /// Base directory of the runs' iceoryx2 files.
    #[arg(long, default_value = ipc::run::DEFAULT_BASE)]
    pub ipc_base: PathBuf,
    /// Which host's domain of the run to join: `plant` (the launcher's) or `controller`
    /// (a controller host's, `hil controller`).
    #[arg(long, value_enum, default_value = "plant")]
    pub site: SiteArg,
    /// Lockstep: the core the chain's stages share, which the launcher holds for the run
    /// (`pipeline.lockstep.share_core`); absent = unpinned.
    #[arg(long)]
    pub chain_core: Option<usize>,
    /// Lose nothing whatever the mode: the recorder of a `hil sim`, which waits for it
    /// (a real-time scenario otherwise drops the oldest, and its ports would not match).
    #[arg(long)]
    pub lossless: bool,
}

impl ProcessArgs {
    /// A process of run `run_id` on the plant host, unpinned, with the mode's loss policy.
    pub fn new(config: PathBuf, run_id: RunId, out: PathBuf, ipc_base: PathBuf) -> Self {
        Self {
            config,
            run_id,
            out,
            ipc_base,
            site: SiteArg::Plant,
            chain_core: None,
            lossless: false,
        }
    }

    /// The command line that parses back into `self` (defaults left out).
    pub fn to_args(&self) -> Vec<OsString> {
        let mut v: Vec<OsString> = vec![
            "--config".into(),
            self.config.clone().into(),
            "--run-id".into(),
            self.run_id.to_string().into(),
            "--out".into(),
            self.out.clone().into(),
            "--ipc-base".into(),
            self.ipc_base.clone().into(),
        ];
        if self.site != SiteArg::Plant {
            v.extend(["--site".into(), self.site.name().into()]);
        }
        if let Some(c) = self.chain_core {
            v.extend(["--chain-core".into(), c.to_string().into()]);
        }
        if self.lossless {
            v.push("--lossless".into());
        }
        v
    }
}

/// The `--site` of a process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SiteArg {
    /// The plant host.
    Plant,
    /// The controller host of a run over the link.
    Controller,
}

impl SiteArg {
    /// Its value on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SiteArg::Plant => "plant",
            SiteArg::Controller => "controller",
        }
    }
}

impl From<SiteArg> for ipc::run::Site {
    fn from(s: SiteArg) -> Self {
        match s {
            SiteArg::Plant => ipc::run::Site::Plant,
            SiteArg::Controller => ipc::run::Site::Controller,
        }
    }
}

pub use ipc::chain;

/// Why a process stopped early.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    /// The configuration could not be used.
    #[error("{0}")]
    Config(String),
    /// The transport failed.
    #[error(transparent)]
    Ipc(#[from] ipc::IpcError),
    /// Waiting for an input failed (watchdog, peer fault, signal).
    #[error(transparent)]
    Wait(#[from] WaitError),
    /// The model refused to go on.
    #[error("{0}")]
    Model(String),
    /// The link to the other host failed (lost, refused).
    #[error("{0}")]
    Link(String),
    /// Nobody came to the other end of the link in time: the run could not be what was
    /// asked for.
    #[error("{0}")]
    NoPeer(String),
    /// The chain stopped answering this process: the real-time plant's rule on consecutive
    /// misses (the positions stopped coming). The fault is a peer's, not this process's.
    #[error("{0}")]
    Stalled(String),
}

/// The exit code of a process that gave up on a peer ([`ProcessError::Stalled`], or its own
/// watchdog): the launcher then says which stage stopped the chain.
pub const EXIT_PEER_STALLED: u8 = 4;

impl ProcessError {
    /// Exit code: 2 for configuration or a peer that never came, 3 when stopped by a
    /// signal, [`EXIT_PEER_STALLED`] when a peer stopped answering, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            ProcessError::Config(_) | ProcessError::NoPeer(_) => 2,
            ProcessError::Wait(WaitError::Stopped) => 3,
            ProcessError::Stalled(_) | ProcessError::Wait(WaitError::Watchdog { .. }) => {
                EXIT_PEER_STALLED
            }
            _ => 1,
        }
    }
}

/// Everything a process loop gets.
pub struct Ctx {
    /// Which process this is.
    pub name: Process,
    /// The run's scenario.
    pub scenario: Scenario,
    /// The run's iceoryx2 endpoint.
    pub endpoint: Endpoint,
    /// Output directory.
    pub out: PathBuf,
    /// Subscriber of the launcher's control topic.
    pub control: Sub<RunControl>,
    /// Warnings from the scheduling set-up.
    pub warnings: Vec<String>,
    /// Lockstep: the core the chain shares (`--chain-core`).
    pub chain_core: Option<usize>,
    /// Frames handled, for the report of a body that fails after some (a plant that gives
    /// up on its peers): the accounting expects every frame a process handled.
    pub frames_handled: u64,
}

impl Ctx {
    /// The run's mode.
    pub fn mode(&self) -> Mode {
        self.scenario.pipeline.mode
    }

    /// How long a process waits for an input before giving up: twice the launcher's
    /// watchdog, so the launcher (which can tell which stage stopped) fires first and the
    /// processes' own watchdog is the backstop for a launcher that died.
    pub fn watchdog(&self) -> Duration {
        Duration::from_secs_f64(2.0 * self.scenario.pipeline.watchdog_s)
    }

    /// A validated input on `topic`, with the run's ordering and wait policy.
    pub fn input<T: ipc::Sample>(
        &self,
        topic: Topic,
        what: &'static str,
    ) -> Result<Inbox<T>, ProcessError> {
        let sub = self
            .endpoint
            .subscriber::<T>(topic, ipc::qos::CHAIN_BUFFER)?;
        let p = &self.scenario.pipeline;
        let spin_ns = match p.wait_strategy() {
            scenario::WaitStrategy::Spin => (p.spin_wait_us * 1e3).round() as u64,
            _ => 0,
        };
        Ok(Inbox::new(
            sub,
            self.endpoint.domain().run_id(),
            p.mode == Mode::Lockstep,
            p.wait_strategy() == scenario::WaitStrategy::Poll,
            what,
        )
        .with_spin(spin_ns))
    }

    /// Wait for the launcher's START; returns its t0 [ns].
    pub fn wait_start(&self) -> Result<u64, ProcessError> {
        // The launcher starts the run once every port is connected: within its connect
        // timeout, or the attach timeout when an external controller is awaited.
        let p = &self.scenario.pipeline;
        let wait_s = match p.controller {
            scenario::ControllerSlot::Builtin => p.connect_timeout_s,
            scenario::ControllerSlot::External | scenario::ControllerSlot::Remote => {
                p.connect_timeout_s + p.attach_timeout_s
            }
        };
        let timeout = Duration::from_secs_f64(wait_s * 2.0);
        let until = std::time::Instant::now() + timeout;
        loop {
            while let Some(c) = self.control.try_recv()? {
                if c.run_id == self.endpoint.domain().run_id().get()
                    && c.command == RunControl::START
                {
                    return Ok(c.t0_ns);
                }
                if c.command == RunControl::STOP {
                    return Err(WaitError::Stopped.into());
                }
            }
            if signals::stop_requested() {
                return Err(WaitError::Stopped.into());
            }
            if std::time::Instant::now() > until {
                return Err(WaitError::Watchdog {
                    what: "the launcher's start".into(),
                    frame: 0,
                    waited_s: timeout.as_secs_f64(),
                }
                .into());
            }
            self.control.wait(Duration::from_millis(20))?;
        }
    }

    /// After the final frame: keep the ports (so the last samples stay readable) until the
    /// launcher says STOP, a signal arrives, or `timeout` passes.
    pub fn wait_stop(&self, timeout: Duration) -> Result<(), ProcessError> {
        let until = std::time::Instant::now() + timeout;
        while std::time::Instant::now() < until && !signals::stop_requested() {
            while let Some(c) = self.control.try_recv()? {
                if c.command == RunControl::STOP {
                    return Ok(());
                }
            }
            self.control.wait(Duration::from_millis(20))?;
        }
        Ok(())
    }

    /// The end of a stage downstream of the plant, after it forwarded the FINAL marker:
    /// publish its last stats, keep the ports until the launcher's STOP, and report.
    pub fn finish(
        &self,
        stats: &mut stats::LiveStats,
        frames: u64,
        inbox: InboxCounters,
        extra: StageReport,
    ) -> Result<Outcome, ProcessError> {
        let dt = self.scenario.base_period_s();
        stats.tick(frames, frames as f64 * dt, true)?;
        self.wait_stop(Duration::from_secs(10))?;
        Ok(Outcome {
            frames,
            inbox,
            extra,
        })
    }

    /// Apply the mode's scheduling to this process: in real time its `pipeline.realtime`
    /// settings, in lockstep the chain's shared core ([`sched::share_core`]) when the
    /// launcher gave one. Call after every port is open, so start-up allocation is done
    /// before memory is locked.
    pub fn enter_schedule(&mut self) {
        if self.mode() != Mode::Realtime {
            if let Some(core) = self.chain_core {
                let w = sched::share_core(core);
                for line in &w {
                    complain!("warning: {}: {line}", self.name.binary());
                }
                self.warnings.extend(w);
            }
            return;
        }
        let rt = &self.scenario.pipeline.realtime;
        let w = sched::apply(&sched::Settings::realtime(rt, self.name));
        for line in &w {
            complain!("warning: {}: {line}", self.name.binary());
        }
        self.warnings.extend(w);
    }
}

/// What a loop returns on success.
pub struct Outcome {
    /// Frames handled.
    pub frames: u64,
    /// Input counters.
    pub inbox: InboxCounters,
    /// Process-specific figures for the report.
    pub extra: StageReport,
}

/// Run a process: parse arguments, install signal handlers, load the run's scenario, open
/// the endpoint, run `body`, write the report, map the result to an exit code.
pub fn main(
    name: Process,
    body: impl FnOnce(&mut Ctx) -> Result<Outcome, ProcessError>,
) -> ExitCode {
    main_with::<NoExtra>(name, |ctx, _| body(ctx))
}

/// No arguments beyond [`ProcessArgs`].
#[derive(Debug, Clone, clap::Args)]
pub struct NoExtra {}

#[derive(Debug, Parser)]
struct FullArgs<A: clap::Args> {
    #[command(flatten)]
    common: ProcessArgs,
    #[command(flatten)]
    extra: A,
}

/// [`main`] for a process with arguments of its own (`A`).
pub fn main_with<A: clap::Args>(
    name: Process,
    body: impl FnOnce(&mut Ctx, &A) -> Result<Outcome, ProcessError>,
) -> ExitCode {
    let full = FullArgs::<A>::parse();
    let args = full.common;
    let extra = full.extra;
    ipc::quiet_logging();
    signals::install();
    signals::die_with_parent();
    let report_path = args.out.join("proc").join(format!("{name}.json"));
    let mut report = Report {
        process: name,
        status: ReportStatus::Failed,
        error: None,
        frames: 0,
        inbox: InboxCounters::default(),
        warnings: Vec::new(),
        cpu_s: Default::default(),
        placement: Default::default(),
        extra: StageReport::None,
    };
    let code = match setup(name, &args) {
        Err(e) => {
            let e_text = chain(&e);
            complain!("error: {}: {e_text}", name.binary());
            report.status = ReportStatus::Failed;
            report.error = Some(e_text);
            e.exit_code()
        }
        Ok(mut ctx) => {
            let result = body(&mut ctx, &extra);
            report.warnings = ctx.warnings.clone();
            match result {
                Ok(o) => {
                    report.status = ReportStatus::Completed;
                    report.frames = o.frames;
                    report.inbox = o.inbox;
                    report.extra = o.extra;
                    0
                }
                Err(e) => {
                    let e_text = chain(&e);
                    complain!("error: {}: {e_text}", name.binary());
                    report.status = ReportStatus::Failed;
                    report.error = Some(e_text);
                    report.frames = ctx.frames_handled;
                    e.exit_code()
                }
            }
        }
    };
    report.cpu_s = report::cpu_time_of_self();
    report.placement = sched::placement_of_self();
    let written =
        std::fs::create_dir_all(report_path.parent().unwrap_or(&args.out)).and_then(|_| {
            let text = serde_json::to_string_pretty(&report).unwrap_or_default();
            files::write_replacing(&report_path, text)
        });
    if let Err(e) = written {
        // The process did its job; the launcher notices the missing report and says so.
        complain!(
            "warning: {}: could not write {}: {e}",
            name.binary(),
            report_path.display()
        );
    }
    ExitCode::from(code)
}

/// The run's loss policy: nothing lost in lockstep, the oldest dropped in real time.
pub fn delivery(s: &Scenario) -> Delivery {
    match s.pipeline.mode {
        Mode::Lockstep => Delivery::Lossless,
        Mode::Realtime => Delivery::DropOldest,
    }
}

/// The run's wake-up policy.
pub fn wakeup(s: &Scenario) -> ipc::Wakeup {
    match s.pipeline.wait_strategy() {
        scenario::WaitStrategy::Auto
        | scenario::WaitStrategy::Event
        | scenario::WaitStrategy::Spin => ipc::Wakeup::Event,
        scenario::WaitStrategy::Poll => ipc::Wakeup::Poll,
        scenario::WaitStrategy::Futex => ipc::Wakeup::Futex,
    }
}

fn setup(name: Process, args: &ProcessArgs) -> Result<Ctx, ProcessError> {
    let scenario = scenario::load(&args.config).map_err(|e| ProcessError::Config(e.to_string()))?;
    let domain = RunDomain::at(args.run_id, &args.ipc_base, args.site.into())?;
    let endpoint = Endpoint::open(
        &domain,
        name.binary(),
        if args.lossless {
            Delivery::Lossless
        } else {
            delivery(&scenario)
        },
        wakeup(&scenario),
    )?;
    let control = endpoint.subscriber::<RunControl>(Topic::Control, 8)?;
    Ok(Ctx {
        name,
        scenario,
        endpoint,
        out: args.out.clone(),
        control,
        warnings: Vec::new(),
        chain_core: args.chain_core,
        frames_handled: 0,
    })
}

/// `println!` that never panics: a closed stdout (a pipe whose reader left, a full disk
/// behind a redirect) must not crash a run, only lose the text.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// `print!` that never panics (see [`say!`]).
#[macro_export]
macro_rules! say_inline {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut out = std::io::stdout();
        let _ = write!(out, $($arg)*);
        let _ = out.flush();
    }};
}

/// `eprintln!` that never panics (see [`say!`]).
#[macro_export]
macro_rules! complain {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: Vec<OsString>) -> Result<ProcessArgs, clap::Error> {
        let argv = std::iter::once(OsString::from("proc")).chain(args);
        FullArgs::<NoExtra>::try_parse_from(argv).map(|f| f.common)
    }

    /// What the launcher writes is what the process reads, every field set or not.
    #[test]
    fn process_args_parse_back_into_what_built_them() {
        let mut a = ProcessArgs::new(
            "/o/config.toml".into(),
            RunId::new(0xab),
            "/o".into(),
            "/dev/shm/x".into(),
        );
        assert_eq!(parse(a.to_args()).unwrap(), a);
        a.site = SiteArg::Controller;
        a.chain_core = Some(1);
        a.lossless = true;
        assert_eq!(parse(a.to_args()).unwrap(), a);
        let mut bad = a.to_args();
        bad[3] = "12".into();
        let e = parse(bad).unwrap_err().to_string();
        assert!(e.contains("--run-id") && e.contains("16 hex digits"), "{e}");
    }
}
