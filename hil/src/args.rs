//! The command line of `hil`: argument types only (the commands take them from here;
//! `dispatch` runs them).
//!
//! Exit codes: 0 success, 1 a run or computation failed, 2 bad input (arguments or files).

use clap::{Args, Parser, Subcommand};

/// Hardware-in-the-loop style F-16 flight-control simulation.
#[derive(Debug, Parser)]
#[command(name = "hil", version, about, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Top-level commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Tools for debugging the flight model: state derivatives and trim.
    #[command(subcommand)]
    Model(ModelCommand),
    /// Run a scenario in one process (the reference the process set must reproduce).
    Sim(SimArgs),
    /// Run a scenario through the process set (plant, sensor, controller, actuator) over iceoryx2.
    Run(RunArgs),
    /// The controller host of a run whose controller is on another computer: join the
    /// plant host's `hil run --controller remote` over the link and fly its controller.
    Controller(ControllerHostArgs),
    /// Benchmarks of the process set and of the transport.
    Bench(BenchArgs),
    /// The wire contract: sample layouts for bindings in other languages.
    #[command(subcommand)]
    Ipc(IpcCommand),
    /// Figures of a run as files (PNG, SVG) and one self-contained index.html: tracking,
    /// surfaces, networks, latency; other runs overlaid with --compare.
    Plot(PlotArgs),
    /// A campaign: one base scenario over grid and random axes, many in-process
    /// simulations on every core, one row each in runs.csv.
    Sweep(SweepArgs),
    /// Pre-flight: can this machine hold the base rate? Kernel, cores, rights, shared
    /// memory, tools, and a timer test with the plant's own loop and settings.
    Doctor(DoctorArgs),
    /// Stability margins by simulation, one loop at a time: gain up and down on each
    /// surface's command, and extra delay on it, bisected until the run departs.
    Margins(MarginsArgs),
    /// Regression test a controller against a recorded run, open loop: the run's recorded
    /// measurements into the controller of its scenario (changed with --set), frame by
    /// frame; its commands against the recorded ones. Exit 0 within tolerance, 1 differs.
    Replay(ReplayArgs),
    /// Compare two run directories closed loop: every trajectory.csv signal frame by frame
    /// (the first divergence), and the flight figures side by side. Exit 0 within
    /// tolerance, 1 differs.
    Diff(DiffArgs),
    /// FMI: the F-16 as a co-simulation FMU (FMI 2.0) for other tools.
    #[command(subcommand)]
    Fmu(FmuCommand),
}

/// `hil fmu`
#[derive(Debug, Subcommand)]
pub enum FmuCommand {
    /// Write the plant of a scenario (the F-16, its damage schedule and actuators) as an
    /// FMI 2.0 co-simulation FMU: inputs the four commands, outputs the 13 states and the
    /// surface positions; one communication step is whole base periods.
    Export(FmuExportArgs),
}

/// `hil fmu export`
#[derive(Debug, Args)]
pub struct FmuExportArgs {
    /// Scenario selection.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// The FMU to write.
    #[arg(long, value_name = "FILE.fmu")]
    pub out: std::path::PathBuf,
}

/// `hil replay`
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The run directory (of `hil run` or `hil sim`): its config.toml and trajectory.csv.
    #[arg(value_name = "RUN_DIR")]
    pub run_dir: std::path::PathBuf,
    /// Change the run's scenario before validation, as a TOML value (repeatable, applied in
    /// order): the change under test, e.g. `--set controller.k1=[0.91,0.9,0.9]`.
    #[arg(long = "set", value_name = "PATH=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Override the scenario's `controller.nn`.
    #[arg(long, value_enum)]
    pub nn: Option<NnArg>,
    /// Start the networks from these saved weights instead of the scenario's.
    #[arg(long, value_name = "FILE")]
    pub load_weights: Option<std::path::PathBuf>,
    /// Absolute tolerance of a command signal, `SIGNAL=ABS` (repeatable; `*=ABS` for every
    /// one): throttle_cmd, elevator_cmd_deg, aileron_cmd_deg, rudder_cmd_deg. Default 0:
    /// bit for bit.
    #[arg(long = "tol", value_name = "SIGNAL=ABS")]
    pub tol: Vec<String>,
    /// Where replay.json goes (default: out/<scenario>/replay).
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Print replay.json instead of the table.
    #[arg(long)]
    pub json: bool,
    /// The controller under test: the built-in law of the (changed) scenario, or a client
    /// of yours (`external`: it attaches to OUT/attach.json as to a lockstep `hil run`).
    #[arg(long, value_enum, default_value = "builtin")]
    pub controller: ReplayController,
    /// With `--controller external`: how long to wait for it to attach [s] (default: the
    /// scenario's `pipeline.attach_timeout_s`).
    #[arg(long, value_name = "S")]
    pub attach_timeout: Option<f64>,
    /// Base directory of iceoryx2's per-run files (`--controller external`).
    #[arg(long, value_name = "DIR", default_value = ipc::run::DEFAULT_BASE, hide = true)]
    pub ipc_base: std::path::PathBuf,
}

/// Who `hil replay` replays through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReplayController {
    /// The built-in law of the run's scenario.
    Builtin,
    /// An external controller that attaches over iceoryx2 (Rust, C, Python clients).
    External,
}

/// `hil diff`
#[derive(Debug, Args)]
pub struct DiffArgs {
    /// The first run directory (the reference).
    #[arg(value_name = "RUN_A")]
    pub run_a: std::path::PathBuf,
    /// The second run directory (the one under test).
    #[arg(value_name = "RUN_B")]
    pub run_b: std::path::PathBuf,
    /// Absolute tolerance of a signal, `SIGNAL=ABS` with SIGNAL a trajectory.csv column
    /// (repeatable; `*=ABS` for every one). Default 0: bit for bit.
    #[arg(long = "tol", value_name = "SIGNAL=ABS")]
    pub tol: Vec<String>,
    /// Print one JSON object (signals, first divergence, metrics) instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// `hil margins`
#[derive(Debug, Args)]
pub struct MarginsArgs {
    /// Scenario selection.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Override the scenario's `controller.nn`.
    #[arg(long, value_enum)]
    pub nn: Option<NnArg>,
    /// What counts as departing: divergence alone; or divergence or a limit cycle; or
    /// either, or tracking lost (an angle's rms error over 5x the unperturbed run's and 1
    /// deg).
    #[arg(long, value_enum, default_value_t = CriterionArg::Tracking)]
    pub criterion: CriterionArg,
    /// One JSON object: `loops.<elevator|aileron|rudder|all>.{gain_margin_up_db,
    /// gain_margin_down_db, delay_margin_ms, beyond, departures, runs}`, and the `scan`'s
    /// steps.
    #[arg(long)]
    pub json: bool,
    /// Worker threads (default: every core).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// The gain scan's step before the bisection [dB], 0.25-20: a departure window
    /// narrower than the step can be stepped over; each point is a run.
    #[arg(long, value_name = "DB", default_value_t = 2.0)]
    pub scan_db: f64,
    /// The delay scan's step before the bisection [ms], one base frame to 200 (whole
    /// frames).
    #[arg(long, value_name = "MS", default_value_t = 10.0)]
    pub scan_ms: f64,
}

/// `hil margins --criterion`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CriterionArg {
    /// The plant leaves its envelope.
    Divergence,
    /// The plant leaves its envelope, or a surface is in a limit cycle.
    LimitCycle,
    /// Either, or tracking lost: alpha's, beta's or phi's rms error over 5x the unperturbed
    /// run's and over 1 deg.
    Tracking,
}

/// `hil doctor`
#[derive(Debug, Args)]
pub struct DoctorArgs {
    /// Length of the timer test [s] (0: no timer test).
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub seconds: f64,
    /// Rate of the timer test [Hz] (default: the scenario's base rate).
    #[arg(long, value_name = "R")]
    pub rate_hz: Option<f64>,
    /// One JSON object: `timer.{p50_us,p99_us,p999_us,max_us,over_budget,wakeups}` and
    /// `checks[]` with `name`, `value`, `verdict`, `advice`.
    #[arg(long)]
    pub json: bool,
    /// The scenario whose real-time settings (plant core, priority, spin) are tested.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Base directory of iceoryx2's per-run files (checked for stale runs).
    #[arg(long, value_name = "DIR", default_value = ipc::run::DEFAULT_BASE, hide = true)]
    pub ipc_base: std::path::PathBuf,
}

/// `hil sweep`
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    /// `merge`: shards into one campaign.
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    /// The campaign file (see campaigns/*.toml).
    #[arg(value_name = "CAMPAIGN.toml", required = true)]
    pub campaign: Option<std::path::PathBuf>,
    /// Output directory (default: out/campaigns/<name>, with -shard-I-of-N for a shard).
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Worker threads (default: every core).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Run one run alone, print its row and the `hil sim` line that reproduces it.
    #[arg(long, value_name = "INDEX", conflicts_with_all = ["resume", "shard"])]
    pub only: Option<u64>,
    /// Continue the campaign in DIR: run only what runs.csv lacks.
    #[arg(long)]
    pub resume: bool,
    /// Run shard I of N (the runs whose index is I modulo N), e.g. `--shard 3/16`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
}

/// `--shard I/N`: the runs whose index is I modulo N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// I, in 0..N.
    pub index: u64,
    /// N, at least 1.
    pub count: u64,
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || "expected I/N with 0 <= I < N, e.g. 3/16".to_string();
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

/// `hil sweep ...`
#[derive(Debug, Subcommand)]
pub enum SweepCommand {
    /// Merge complete shard directories of one campaign into one.
    Merge(MergeArgs),
}

/// `hil sweep merge`
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard directories (every shard of the split, once).
    #[arg(value_name = "SHARD_DIR", required = true, num_args = 1..)]
    pub shards: Vec<std::path::PathBuf>,
    /// Where the merged campaign goes.
    #[arg(long, value_name = "DIR")]
    pub out: std::path::PathBuf,
}

/// `hil plot`
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A run directory of `hil sim` or `hil run` (config.toml, summary.json,
    /// trajectory.csv, latency/), a campaign directory (campaign.toml, runs.csv) or a
    /// `hil bench realtime` directory (bench.json: its histograms).
    #[arg(value_name = "RUN_DIR")]
    pub run_dir: std::path::PathBuf,
    /// Where the figures go (default: RUN_DIR/figures).
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// File format of the figures.
    #[arg(long, value_enum, default_value = "both")]
    pub format: PlotFormat,
    /// Other run directories to overlay, named in the legends by their path.
    #[arg(long, value_name = "RUN_DIR", num_args = 1..)]
    pub compare: Vec<std::path::PathBuf>,
    /// Campaign maps: the column across (default: the second grid axis, or the first
    /// random axis).
    #[arg(long, value_name = "COLUMN")]
    pub x: Option<String>,
    /// Campaign maps: the column up (default: the first grid axis, or the second random
    /// axis).
    #[arg(long, value_name = "COLUMN")]
    pub y: Option<String>,
    /// Campaign maps: one map per value of this column, side by side (default: the third
    /// grid axis).
    #[arg(long, value_name = "COLUMN")]
    pub facet: Option<String>,
    /// Campaign maps: the metric coloured (default: the campaign's `worst` metric).
    #[arg(long, value_name = "NAME")]
    pub metric: Option<String>,
    /// Campaign maps: bins of a random axis.
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub bins: usize,
    /// The seed's figures as the seed lays them out (Fig. 2 to 5), each with ideal and with
    /// the F-16's actuators: simulates the runs they need into RUN_DIR/runs and draws them
    /// into RUN_DIR/figures.
    #[arg(long, conflicts_with_all = ["compare", "x", "y", "facet", "metric"])]
    pub seed: bool,
}

/// Figure file formats of `hil plot`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlotFormat {
    /// PNG only.
    Png,
    /// SVG only.
    Svg,
    /// Both.
    Both,
}

/// `hil ipc ...`
#[derive(Debug, Subcommand)]
pub enum IpcCommand {
    /// Each sample type's size, alignment, iceoryx2 type name and field offsets, from the
    /// Rust types (see docs/wire.md).
    Layout(LayoutArgs),
}

/// `hil ipc layout`
#[derive(Debug, Args)]
pub struct LayoutArgs {
    /// One JSON object (types, flags, quality of service).
    #[arg(long, conflicts_with = "c_header")]
    pub json: bool,
    /// A C header with the structs and static asserts on their sizes and offsets.
    #[arg(long)]
    pub c_header: bool,
}

/// `hil bench`
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Which benchmark.
    #[command(subcommand)]
    pub command: BenchCommand,
}

/// `hil bench ...`
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Lockstep process set vs the in-process simulation: the cost of IPC.
    Pipeline(PipelineBenchArgs),
    /// Round trip and one-way latency of the ipc layer vs a Unix-socket baseline.
    Transport(TransportBenchArgs),
    /// Campaign throughput: the same runs with 1 worker and with N, runs per second and
    /// their ratio.
    Sweep(SweepBenchArgs),
    /// The chain beside the floor under it: cyclictest at the plant's core and priority,
    /// then the chain in real time, idle and under each load, in one invocation;
    /// `DIR/bench.json`.
    Realtime(RealtimeBenchArgs),
    /// (internal) one node of `hil bench realtime`'s bare ring.
    #[command(hide = true)]
    RingNode(RingNodeArgs),
    /// (internal) the other side of `hil bench transport`.
    #[command(hide = true)]
    Pong(PongArgs),
}

/// A load of `hil bench realtime`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RtLoad {
    /// Nothing else running.
    None,
    /// stress-ng CPU workers, one per CPU.
    Cpu,
    /// stress-ng memory workers, one per CPU, 25 % of memory.
    Memory,
    /// stress-ng disk writers and mixed I/O in the output directory.
    Io,
    /// hackbench (rt-tests) in a loop: scheduler and socket load.
    Hackbench,
}

/// `hil bench realtime`
#[derive(Debug, Args)]
pub struct RealtimeBenchArgs {
    /// Seconds per row.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Slices per row: a load's rows run in turns of `seconds / slices` (cyclictest, ring,
    /// chain, cyclictest, ...) and each row is its slices' histograms added, so the three
    /// share the host's quiet and busy spells instead of each having its own ten seconds.
    /// At least 0.5 s a slice.
    #[arg(long, default_value_t = 5)]
    pub slices: u32,
    /// Loads, each a phase of its own (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "none,cpu")]
    pub load: Vec<RtLoad>,
    /// The chain's scenario (built-in).
    #[arg(long, default_value = "case1")]
    pub scenario: String,
    /// Change the scenario for every row (repeatable, as `hil run --set`): the chain runs
    /// with it, the ring and cyclictest take its cores, priorities and idle states, e.g.
    /// `--set pipeline.realtime.cpu_idle='"os"'`.
    #[arg(long = "set", value_name = "PATH=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Output directory: bench.json and the chain's run directories.
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Base directory of iceoryx2's per-run files.
    #[arg(long, default_value = ipc::run::DEFAULT_BASE, hide = true)]
    pub ipc_base: std::path::PathBuf,
}

/// `hil bench pipeline`
#[derive(Debug, Args)]
pub struct PipelineBenchArgs {
    /// Built-in scenario.
    #[arg(long, default_value = "case1")]
    pub scenario: String,
    /// Runs of each variant; medians are reported.
    #[arg(long, default_value_t = 5)]
    pub runs: usize,
    /// Only the rows whose name contains this text, e.g. `sim` or `futex` (the baseline
    /// row always runs: the ratios need it).
    #[arg(long, value_name = "TEXT")]
    pub only: Option<String>,
    /// Base directory of iceoryx2's per-run files.
    #[arg(long, default_value = ipc::run::DEFAULT_BASE, hide = true)]
    pub ipc_base: std::path::PathBuf,
}

/// `hil bench sweep`
#[derive(Debug, Args)]
pub struct SweepBenchArgs {
    /// The campaign (its first runs are used).
    #[arg(long, default_value = "campaigns/monte_carlo_case1.toml")]
    pub campaign: std::path::PathBuf,
    /// Runs per measurement.
    #[arg(long, default_value_t = 100)]
    pub runs: u64,
    /// Workers of the parallel measurement (default: every core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Repetitions of the pair; medians are reported.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
}

/// `hil bench transport`
#[derive(Debug, Args)]
pub struct TransportBenchArgs {
    /// Measured round trips per row.
    #[arg(long, default_value_t = 20_000)]
    pub samples: usize,
    /// Round trips before measuring.
    #[arg(long, default_value_t = 1_000)]
    pub warmup: usize,
    /// Base directory of iceoryx2's per-run files.
    #[arg(long, default_value = ipc::run::DEFAULT_BASE, hide = true)]
    pub ipc_base: std::path::PathBuf,
}

/// `hil bench pong` (internal): `hil bench transport` starts it with [`Self::to_args`].
#[derive(Debug, Clone, PartialEq, Eq, Args)]
pub struct PongArgs {
    /// Transport to answer on.
    #[arg(long, value_enum)]
    pub transport: Transport,
    /// Benchmark run id (16 hex digits).
    #[arg(long)]
    pub run_id: ipc::RunId,
    /// Socket path (socket transport).
    #[arg(long)]
    pub socket: std::path::PathBuf,
    /// Core to pin to.
    #[arg(long)]
    pub core: Option<usize>,
    /// Base directory of iceoryx2's per-run files.
    #[arg(long, default_value = ipc::run::DEFAULT_BASE)]
    pub ipc_base: std::path::PathBuf,
}

impl PongArgs {
    /// `bench pong` and the arguments that parse back into `self`.
    pub fn to_args(&self) -> Vec<std::ffi::OsString> {
        use clap::ValueEnum as _;
        let mut v: Vec<std::ffi::OsString> = vec!["bench".into(), "pong".into()];
        if let Some(t) = self.transport.to_possible_value() {
            v.extend(["--transport".into(), t.get_name().into()]);
        }
        v.extend([
            "--run-id".into(),
            self.run_id.to_string().into(),
            "--socket".into(),
            self.socket.clone().into(),
            "--ipc-base".into(),
            self.ipc_base.clone().into(),
        ]);
        if let Some(c) = self.core {
            v.extend(["--core".into(), c.to_string().into()]);
        }
        v
    }
}

/// A node of the bare ring: the chain's stage whose samples and placement it takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RingRole {
    /// The timing master (publishes PlantState, waits for Surfaces).
    Plant,
    /// PlantState in, Measurement out.
    Sensor,
    /// Measurement in, Command out.
    Controller,
    /// Command in, Surfaces out.
    Actuator,
}

/// `hil bench ring-node` (internal): `hil bench realtime` starts four with
/// [`Self::to_args`].
#[derive(Debug, Clone, PartialEq, Eq, Args)]
pub struct RingNodeArgs {
    /// Which node.
    #[arg(long, value_enum)]
    pub role: RingRole,
    /// The ring's run id (16 hex digits).
    #[arg(long)]
    pub run_id: ipc::RunId,
    /// Frames the master runs.
    #[arg(long, default_value_t = 0)]
    pub frames: u64,
    /// Frame period [ns].
    #[arg(long, default_value_t = 1_000_000)]
    pub period_ns: u64,
    /// CLOCK_MONOTONIC time of frame 0 [ns]; 0: 50 ms after every node connected.
    #[arg(long, default_value_t = 0)]
    pub t0_ns: u64,
    /// Deadline of a frame after its start [ns].
    #[arg(long, default_value_t = 900_000)]
    pub budget_ns: u64,
    /// Core to pin to.
    #[arg(long)]
    pub core: Option<usize>,
    /// SCHED_FIFO priority.
    #[arg(long)]
    pub priority: Option<u8>,
    /// Hold every core out of idle states (`pipeline.realtime.cpu_idle = "poll"`).
    #[arg(long)]
    pub poll_idle: bool,
    /// Wake with futexes in the run's shared page instead of iceoryx2 events (the chain's
    /// `pipeline.wait = "futex"`).
    #[arg(long)]
    pub futex: bool,
    /// The master's result (JSON).
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Base directory of iceoryx2's per-run files.
    #[arg(long)]
    pub ipc_base: std::path::PathBuf,
}

impl RingNodeArgs {
    /// `bench ring-node` and the arguments that parse back into `self`.
    pub fn to_args(&self) -> Vec<std::ffi::OsString> {
        use clap::ValueEnum as _;
        let mut v: Vec<std::ffi::OsString> = vec!["bench".into(), "ring-node".into()];
        if let Some(r) = self.role.to_possible_value() {
            v.extend(["--role".into(), r.get_name().into()]);
        }
        for (k, x) in [
            ("--run-id", self.run_id.to_string()),
            ("--frames", self.frames.to_string()),
            ("--period-ns", self.period_ns.to_string()),
            ("--t0-ns", self.t0_ns.to_string()),
            ("--budget-ns", self.budget_ns.to_string()),
        ] {
            v.extend([k.into(), x.into()]);
        }
        v.extend(["--ipc-base".into(), self.ipc_base.clone().into()]);
        if let Some(c) = self.core {
            v.extend(["--core".into(), c.to_string().into()]);
        }
        if let Some(p) = self.priority {
            v.extend(["--priority".into(), p.to_string().into()]);
        }
        if self.poll_idle {
            v.push("--poll-idle".into());
        }
        if self.futex {
            v.push("--futex".into());
        }
        if let Some(o) = &self.out {
            v.extend(["--out".into(), o.clone().into()]);
        }
        v
    }
}

/// Transport of one `hil bench transport` row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Transport {
    /// ipc layer, the receiver sleeps on an iceoryx2 event.
    Event,
    /// ipc layer, the receiver sleeps on the run's futex page.
    Futex,
    /// ipc layer, the receiver spins on its queue.
    Poll,
    /// A Unix stream socket carrying the same payload bytes (the baseline).
    Socket,
}

impl Transport {
    /// The ipc wake-up of this row (the socket row does not use ipc).
    pub fn wakeup(self) -> ipc::Wakeup {
        match self {
            Transport::Event => ipc::Wakeup::Event,
            Transport::Futex => ipc::Wakeup::Futex,
            Transport::Poll | Transport::Socket => ipc::Wakeup::Poll,
        }
    }
}

/// Frame mode of `hil run`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// Nobody sleeps; each stage waits for its input. Deterministic.
    Lockstep,
    /// Absolute-deadline frames at the base rate.
    Realtime,
}

impl From<ModeArg> for scenario::Mode {
    fn from(m: ModeArg) -> Self {
        match m {
            ModeArg::Lockstep => scenario::Mode::Lockstep,
            ModeArg::Realtime => scenario::Mode::Realtime,
        }
    }
}

/// `hil run`
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario selection.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Frame mode (default: the scenario's `pipeline.mode`, lockstep unless set).
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Simulated duration [s], overriding the scenario's.
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub duration: Option<f64>,
    /// Output directory (default: out/<scenario>/<mode>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Deadline misses allowed for a passing verdict (default: the scenario's).
    #[arg(long, value_name = "N")]
    pub max_misses: Option<u64>,
    /// Real time paced at F x the wall clock (0.2: five times slower, deadlines scaled
    /// alike; 2: twice as fast); `pipeline.speed`.
    #[arg(long, value_name = "F")]
    pub speed: Option<f64>,
    /// Draw the figures into DIR/figures at the end (as `hil plot DIR`).
    #[arg(long)]
    pub plot: bool,
    /// Override the scenario's `controller.nn`.
    #[arg(long, value_enum)]
    pub nn: Option<NnArg>,
    /// Who fills the controller slot (default: the scenario's `pipeline.controller`):
    /// `builtin`, `external` (a process of yours attaches over iceoryx2), `remote` (a
    /// controller host over the link) or `fmu:PATH.fmu` (a co-simulation FMU hosted in the
    /// controller process; docs/wire.md, "A controller FMU").
    #[arg(long, value_name = "builtin|external|remote|fmu:PATH", value_parser = parse_controller)]
    pub controller: Option<ControllerArg>,
    /// With `--controller fmu:PATH`.
    #[command(flatten)]
    pub fmu: FmuArgs,
    /// How long to wait for an external controller to attach, or a controller host to
    /// connect [s].
    #[arg(long, value_name = "S")]
    pub attach_timeout: Option<f64>,
    /// With `--controller remote`: where this host listens for the controller host,
    /// `tcp/ADDR:PORT` (default: the scenario's `pipeline.link.endpoint`, loopback).
    #[arg(long, value_name = "tcp/ADDR:PORT")]
    pub link: Option<String>,
    /// Allow `--link` beyond loopback: anyone who reaches the port can join the run.
    #[arg(long)]
    pub link_expose: bool,
    /// TLS on the link: this host's certificate (PEM); the controller host verifies it
    /// with `hil controller --tls-ca`.
    #[arg(long, value_name = "FILE.pem", requires = "link_key")]
    pub link_cert: Option<std::path::PathBuf>,
    /// TLS on the link: this host's private key (PEM).
    #[arg(long, value_name = "FILE.pem", requires = "link_cert")]
    pub link_key: Option<std::path::PathBuf>,
    /// Mutual TLS: admit only controller hosts whose certificate this CA signed.
    #[arg(long, value_name = "FILE.pem", requires = "link_cert")]
    pub link_client_ca: Option<std::path::PathBuf>,
    /// Saved network weights.
    #[command(flatten)]
    pub weights: WeightsArgs,
    /// Recording.
    #[command(flatten)]
    pub record: RecordArgs,
    /// Base directory of iceoryx2's per-run files.
    #[arg(long, value_name = "DIR", default_value = ipc::run::DEFAULT_BASE, hide = true)]
    pub ipc_base: std::path::PathBuf,
}

/// Who fills the controller slot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ControllerArg {
    /// The built-in Shin & Kim law.
    Builtin,
    /// A process of your own that attaches over iceoryx2 (`DIR/attach.json`, docs/wire.md).
    External,
    /// A controller on another host, over the link (`hil controller` there).
    Remote,
    /// A co-simulation FMU (FMI 2.0) in the controller process.
    Fmu(std::path::PathBuf),
}

/// Options of a controller FMU.
#[derive(Debug, Clone, Default, Args)]
pub struct FmuArgs {
    /// A mapping file for an FMU whose variable names differ from the convention's
    /// (`[names] alpha_rad = "AoA"`; docs/wire.md); `controller.fmu.mapping`.
    #[arg(long, value_name = "FILE.toml")]
    pub fmu_mapping: Option<std::path::PathBuf>,
    /// A shared library to load, symbols global, before the FMU's binary (repeatable): a
    /// pythonfmu FMU needs libpython this way; `controller.fmu.preload`.
    #[arg(long, value_name = "LIB.so")]
    pub fmu_preload: Vec<std::path::PathBuf>,
}

/// `builtin`, `external`, `remote` or `fmu:PATH`.
pub fn parse_controller(s: &str) -> Result<ControllerArg, String> {
    match s {
        "builtin" => Ok(ControllerArg::Builtin),
        "external" => Ok(ControllerArg::External),
        "remote" => Ok(ControllerArg::Remote),
        _ => match s.strip_prefix("fmu:") {
            Some(p) if !p.is_empty() => Ok(ControllerArg::Fmu(p.into())),
            _ => Err(format!(
                "{s:?}: one of builtin, external, remote, fmu:PATH.fmu"
            )),
        },
    }
}

/// `hil sim --controller`: the sim flies in one process, so `builtin` or `fmu:PATH`.
pub fn parse_sim_controller(s: &str) -> Result<ControllerArg, String> {
    match parse_controller(s)? {
        c @ (ControllerArg::Builtin | ControllerArg::Fmu(_)) => Ok(c),
        _ => Err(format!(
            "{s:?}: hil sim flies in one process: builtin or fmu:PATH.fmu (an external or remote controller needs hil run)"
        )),
    }
}

/// `hil controller`
#[derive(Debug, Args)]
pub struct ControllerHostArgs {
    /// The plant host's link, `tcp/ADDR:PORT`.
    #[arg(long, value_name = "tcp/ADDR:PORT")]
    pub link: String,
    /// Leave the controller slot on this host to a process of your own (attach.json in
    /// the output directory, as with `hil run --controller external`).
    #[arg(long)]
    pub external: bool,
    /// Refuse to fly unless the plant host's scenario matches this one (the run's
    /// pipeline, duration and name may differ). Default: fly the plant host's.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output directory (default: out/controller-host).
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// How long to wait for the plant host [s].
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub connect_timeout: f64,
    /// CA that signs the plant host's certificate: the link uses TLS.
    #[arg(long, value_name = "FILE.pem")]
    pub tls_ca: Option<std::path::PathBuf>,
    /// This host's certificate, for mutual TLS.
    #[arg(
        long,
        value_name = "FILE.pem",
        requires = "tls_key",
        requires = "tls_ca"
    )]
    pub tls_cert: Option<std::path::PathBuf>,
    /// This host's private key, for mutual TLS.
    #[arg(long, value_name = "FILE.pem", requires = "tls_cert")]
    pub tls_key: Option<std::path::PathBuf>,
    /// Base directory of iceoryx2's per-run files.
    #[arg(long, value_name = "DIR", default_value = ipc::run::DEFAULT_BASE, hide = true)]
    pub ipc_base: std::path::PathBuf,
}

/// Which scenario to run.
#[derive(Debug, Clone, Args)]
pub struct ScenarioArgs {
    /// A built-in scenario (scenarios/*.toml). Default: case1.
    #[arg(
        long,
        value_name = "NAME",
        conflicts_with = "config",
        value_parser = clap::builder::PossibleValuesParser::new(scenario::BUILTIN.iter().map(|(n, _)| *n))
    )]
    pub scenario: Option<String>,
    /// A scenario file (see scenarios/reference.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<std::path::PathBuf>,
    /// Override one field before validation, as a TOML value (repeatable, applied in
    /// order): `--set actuator.delay_s=0.05 --set damage[0].elevator=0.3`.
    #[arg(long = "set", value_name = "PATH=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
}

/// Networks on, off or frozen, overriding the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NnArg {
    /// Networks adapt online.
    On,
    /// Nominal backstepping only.
    Off,
    /// Networks applied with fixed weights (the initial draw, or `--load-weights`).
    Frozen,
    /// The null model: each network a single adaptive bias (README, "What the networks do").
    Bias,
}

/// Saved network weights.
#[derive(Debug, Clone, Default, Args)]
pub struct WeightsArgs {
    /// Start the networks from weights an earlier run saved (refused when their shapes or
    /// input scaling differ from this scenario's networks).
    #[arg(long, value_name = "FILE")]
    pub load_weights: Option<std::path::PathBuf>,
    /// Save both networks' final weights here (JSON, with the scenario and input scaling).
    #[arg(long, value_name = "FILE")]
    pub save_weights: Option<std::path::PathBuf>,
}

/// Where a run is recorded (rerun).
#[derive(Debug, Clone, Args)]
pub struct RecordArgs {
    /// Write the rerun recording here (default: DIR/run.rrd).
    #[arg(long, value_name = "FILE.rrd", conflicts_with = "no_record")]
    pub record: Option<std::path::PathBuf>,
    /// Do not write a recording file.
    #[arg(long)]
    pub no_record: bool,
    /// Start a local rerun viewer and stream the run to it.
    #[arg(long)]
    pub spawn: bool,
    /// Stream the run to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy.
    #[arg(long, value_name = "URL")]
    pub connect: Option<String>,
    /// How the recording file is compressed: off (the default: less CPU beside the
    /// chain, about twice the size) or lz4.
    #[arg(long, value_enum, default_value_t)]
    pub rrd_compression: crate::recording::Compression,
}

impl RecordArgs {
    /// The recording of a run writing into `dir`.
    pub fn recording(&self, dir: &std::path::Path) -> crate::recording::Recording {
        crate::recording::Recording {
            file: if self.no_record {
                None
            } else {
                Some(self.record.clone().unwrap_or_else(|| dir.join("run.rrd")))
            },
            spawn: self.spawn,
            connect: self.connect.clone(),
            compression: self.rrd_compression,
        }
    }
}

/// `hil sim`
#[derive(Debug, Args)]
pub struct SimArgs {
    /// Scenario selection.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Override the scenario's `controller.nn`.
    #[arg(long, value_enum)]
    pub nn: Option<NnArg>,
    /// The controller: `builtin` (the scenario's law) or `fmu:PATH.fmu` (a co-simulation
    /// FMU in the law's place; docs/wire.md, "A controller FMU").
    #[arg(long, value_name = "builtin|fmu:PATH", value_parser = parse_sim_controller)]
    pub controller: Option<ControllerArg>,
    /// With `--controller fmu:PATH`.
    #[command(flatten)]
    pub fmu: FmuArgs,
    /// Output directory (default: out/<scenario>/sim).
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Also run with the networks off and with the null model (each network one adaptive
    /// bias), and report all three.
    #[arg(long)]
    pub compare_baseline: bool,
    /// Draw the figures into DIR/figures at the end (as `hil plot DIR`; with
    /// --compare-baseline, the baseline overlaid).
    #[arg(long)]
    pub plot: bool,
    /// Saved network weights.
    #[command(flatten)]
    pub weights: WeightsArgs,
    /// Recording.
    #[command(flatten)]
    pub record: RecordArgs,
    /// Base directory of iceoryx2's per-run files (the recorder is fed over iceoryx2).
    #[arg(long, value_name = "DIR", default_value = ipc::run::DEFAULT_BASE, hide = true)]
    pub ipc_base: std::path::PathBuf,
}

/// `hil model ...`
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Print the 13 state derivatives for a state and control.
    Derivs(DerivsArgs),
    /// Trim for straight-and-level flight or a steady coordinated turn.
    Trim(TrimArgs),
}

/// Model variant options shared by the model tools.
#[derive(Debug, Clone, Args)]
pub struct ModelArgs {
    /// Centre of gravity, fraction of the mean chord.
    #[arg(long, default_value_t = 0.35, allow_hyphen_values = true)]
    pub xcg: f64,
    /// Use exact inertia expressions instead of the rounded c1..c9 of the published listing.
    #[arg(long)]
    pub exact_inertia: bool,
    /// Correct the two known damping-table typos (CYp at 45 deg, Cmq at -5 deg).
    #[arg(long)]
    pub corrected_damping: bool,
}

/// `hil model derivs`
#[derive(Debug, Args)]
pub struct DerivsArgs {
    /// 13 comma-separated states: Vt,alpha,beta,phi,theta,psi,p,q,r,north,east,altitude,power
    /// (ft/s, rad, rad/s, ft, percent).
    #[arg(
        long,
        allow_hyphen_values = true,
        value_delimiter = ',',
        required = true,
        value_name = "V1,...,V13"
    )]
    pub state: Vec<f64>,
    /// 4 comma-separated controls: throttle (0..1), elevator, aileron, rudder (deg).
    #[arg(
        long,
        allow_hyphen_values = true,
        value_delimiter = ',',
        required = true,
        value_name = "T,E,A,R"
    )]
    pub control: Vec<f64>,
    /// Model variant.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `hil model trim`
#[derive(Debug, Args)]
pub struct TrimArgs {
    /// True airspeed [ft/s].
    #[arg(long, allow_hyphen_values = true)]
    pub vt: f64,
    /// Altitude [ft].
    #[arg(long, allow_hyphen_values = true)]
    pub alt: f64,
    /// Turn rate [rad/s]; 0 (default) trims straight-and-level flight.
    #[arg(
        long,
        default_value_t = 0.0,
        allow_hyphen_values = true,
        value_name = "RAD_S"
    )]
    pub turn_rate: f64,
    /// Model variant.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}
