//! The recorder: a process outside the real-time chain that subscribes to every topic and
//! writes the run through the rerun SDK, to a `.rrd` file and/or a live viewer. The flight
//! and the wall-clock data (latency, misses) are one recording in two files
//! (`run.rrd`, `run.timing.rrd`), so a lockstep `run.rrd` is the same run after run.
//!
//! It watches the run with the same [`monitor::Monitor`] as the launcher (polling, so
//! nobody in the chain wakes it or waits for it), and sends columns in batches (a chunk
//! per entity), so one rerun call covers thousands of frames. Entity paths are listed
//! in [`ENTITIES`] and in the README. The blueprint travels inside the recording, so the
//! viewer opens on the seed's views.
#![warn(missing_docs)]

mod blueprint;
mod layout;
pub mod sink;

use f16_model::{CONTROL_LIMITS, RAD_TO_DEG, idx};
use frame::Schedule;
use ipc::ProcessStats;
use layout::{BaseFrame, ControllerFrame, Group, SURFACES};
use monitor::{Miss, Monitor, Observer, Rebuilt, by_topic_name};
use report::metrics::AmeMeter;
use report::oscillation::WindowPeak;
use rerun::external::arrow::array::{ArrayRef, Float64Array};
use rerun::log::{Chunk, ChunkId, RowId};
use rerun::sink::{LogSink, MultiSink};
use rerun::{
    RecordingStream, Scalars, SerializedComponentBatch, SerializedComponentColumn, SeriesLines,
    TextDocument, TextLog, TimeColumn,
};
use runtime::report::RecorderReport;
use runtime::{Ctx, InboxCounters, Outcome, Process, ProcessError, StageReport};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Where the recording goes (extra arguments of the recorder binary).
#[derive(Debug, Clone, clap::Args)]
pub struct SinkArgs {
    /// Write the recording to this `.rrd` file.
    #[arg(long, value_name = "FILE.rrd")]
    pub record: Option<PathBuf>,
    /// Start a local rerun viewer and stream to it.
    #[arg(long)]
    pub spawn: bool,
    /// Stream to a running viewer, e.g. `rerun+http://127.0.0.1:9876/proxy`.
    #[arg(long, value_name = "URL")]
    pub connect: Option<String>,
    /// How the file's chunks are compressed.
    #[arg(long, value_enum, default_value_t)]
    pub compression: sink::Compression,
}

/// Every entity path the recorder writes, with what it holds. A path with series in
/// brackets is one entity holding those series as the instances of each row, in that
/// order (their names travel in the recording as `SeriesLines` names).
pub const ENTITIES: &[(&str, &str)] = &[
    (
        "tracking/{alpha,beta,phi}_deg [state, reference, measured]",
        "true state, filtered reference x1d, sensor output; every base frame [deg]",
    ),
    (
        "surfaces/{elevator,aileron,rudder}_deg [commanded, actual]",
        "controller command and the position the plant applied; every base frame [deg]",
    ),
    (
        "surfaces/{elevator,aileron,rudder}_deg/{limit_min,limit_max}",
        "position limits [deg]",
    ),
    (
        "surfaces/abs_rate_deg_s [elevator, aileron, rudder]",
        "|rate| of each surface's position over the frame before; every base frame [deg/s]",
    ),
    (
        "surfaces/abs_rate_deg_s/limit_{elevator,aileron,rudder}",
        "the rate limit in force (absent with ideal actuators or none configured) [deg/s]",
    ),
    (
        "surfaces/command_rate_over_limit [elevator, aileron, rudder]",
        "|command rate| between controller steps over the rate limit (the one in force, else the F-16's); controller frames",
    ),
    (
        "surfaces/oscillation/{amplitude_deg,frequency_hz} [elevator, aileron, rudder]",
        "each detector window's largest peak (report::oscillation), at the window's end, every 0.5 s",
    ),
    (
        "events/limit_cycle",
        "a surface's limit cycle, when the detector first flags it (text log)",
    ),
    (
        "rates/state_deg_s [p, q, r]",
        "body rates, every base frame [deg/s]",
    ),
    (
        "rates/virtual_deg_s [p virtual, q virtual, r virtual]",
        "virtual control x2d, controller frames [deg/s]",
    ),
    (
        "flight/vt_ft_s, flight/altitude_ft, flight/theta_deg",
        "airspeed, altitude, pitch, every base frame",
    ),
    (
        "flight/throttle, flight/power_pct",
        "throttle command and engine power, every base frame",
    ),
    (
        "controller/reference_deg [alpha, beta, phi]",
        "the reference the controller reports (its telemetry), controller frames [deg]: the \
         built-in law's x1d; an external controller's own view (tracking/ shows the \
         scenario's, which the summary measures against)",
    ),
    (
        "nn/norm [w1, v1, w2, v2]",
        "Frobenius norms of the network weights, controller frames",
    ),
    (
        "nn/eps1 [alpha_rad, beta_rad, phi_rad], nn/eps2 [p_rad_s, q_rad_s, r_rad_s]",
        "one-step prediction errors, controller frames",
    ),
    (
        "ame/slow [CX_pct, CY_pct, CZ_pct], ame/fast [Cl_pct, Cm_pct, Cn_pct]",
        "running average aerodynamic modelling error, controller frames",
    ),
    ("events/damage", "damage events (text log at their time)"),
    (
        "events/deadline_miss",
        "every deadline miss, with the frame's timing (text log; in the timing file)",
    ),
    (
        "latency/<measurement>/{p50,p99,p999,max}_us",
        "per-second percentiles from each process's stats (in the timing file)",
    ),
    (
        "nn/hidden_sd_units [nn1, nn2]",
        "spread of each network's hidden layer across its units (controller frames)",
    ),
    (
        "nn/hidden_sd_steps [nn1, nn2]",
        "spread of each network's hidden units over the steps so far (controller frames)",
    ),
    (
        "nn/change_rel [w1, v1, w2, v2]",
        "relative change of each layer from its initial draw (controller frames)",
    ),
    (
        "controller/fast_estimator/effectiveness [elevator, aileron, rudder]",
        "the estimate of each surface's effectiveness, the seed's delay compensation's or INDI's (controller frames; 0 without one)",
    ),
    (
        "config",
        "the run's resolved scenario (text document, static)",
    ),
];

/// [`FrameWriter::flush_due`] for `buffered` frames waiting, `sent` sent, `total` in the run.
fn flush_due(buffered: u64, sent: u64, total: u64) -> bool {
    let left = total.saturating_sub(sent + buffered);
    buffered >= FrameWriter::FLUSH_ROWS as u64
        || (left <= FrameWriter::TAIL_ROWS && buffered >= FrameWriter::TAIL_ROWS)
}

/// Column buffers of one rate (base or controller frames, detector windows), flushed as
/// one chunk per group.
struct Columns<I: 'static> {
    groups: &'static [Group<I>],
    t_s: Vec<f64>,
    frame: Vec<i64>,
    wall_s: Vec<f64>,
    /// Per group, its rows one after the other (row-major).
    values: Vec<Vec<f64>>,
}

impl<I: 'static> Columns<I> {
    fn new(groups: &'static [Group<I>]) -> Self {
        Self {
            groups,
            t_s: Vec::new(),
            frame: Vec::new(),
            wall_s: Vec::new(),
            values: groups.iter().map(|_| Vec::new()).collect(),
        }
    }

    /// One frame: each group fills its values from `input`.
    fn push(&mut self, t_s: f64, frame: u64, wall_s: f64, input: &I) {
        self.t_s.push(t_s);
        self.frame.push(frame as i64);
        self.wall_s.push(wall_s);
        for (g, col) in self.groups.iter().zip(self.values.iter_mut()) {
            let at = col.len();
            col.resize(at + g.names.len(), 0.0);
            (g.fill)(input, &mut col[at..]);
        }
    }

    fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Send what is buffered; returns the rows sent.
    fn flush(&mut self, rec: &RecordingStream) -> Result<u64, rerun::RecordingStreamError> {
        let rows = self.t_s.len();
        if rows == 0 {
            return Ok(0);
        }
        // Built once and shared by every group (the buffers are reference-counted).
        let times = [
            TimeColumn::new_duration_secs("sim_time", self.t_s.iter().copied()),
            TimeColumn::new_sequence("frame", self.frame.iter().copied()),
            TimeColumn::new_timestamp_secs_since_epoch("wall_time", self.wall_s.iter().copied()),
        ];
        for (g, col) in self.groups.iter().zip(self.values.iter_mut()) {
            let n = g.names.len();
            // The buffer becomes the arrow array as it is (no per-value conversion), and
            // the next flush starts a buffer of the same size.
            let values = std::mem::replace(col, Vec::with_capacity(col.capacity()));
            let array: ArrayRef = Arc::new(Float64Array::from(values));
            let column = SerializedComponentBatch::new(array, Scalars::descriptor_scalars())
                .partitioned(std::iter::repeat_n(n, rows))?;
            rec.send_chunk(sorted_chunk(g.path, rows, &times, column)?);
        }
        self.t_s.clear();
        self.frame.clear();
        self.wall_s.clear();
        Ok(rows as u64)
    }
}

/// One entity's rows as a chunk, marked sorted: they come in frame order. `send_columns`
/// would sort them first (a stable sort of the rows by every timeline, per chunk) and
/// collect the row ids into a vector grown as it goes (`cargo bench -p recorder`).
fn sorted_chunk(
    path: &str,
    rows: usize,
    times: &[TimeColumn],
    column: SerializedComponentColumn,
) -> Result<Chunk, rerun::log::ChunkError> {
    let id = ChunkId::new();
    let mut row_ids = Vec::with_capacity(rows);
    let mut row = RowId::from_tuid(id.as_tuid().next());
    for _ in 0..rows {
        row_ids.push(row);
        row = row.next();
    }
    Chunk::new(
        id,
        path.into(),
        Some(true),
        RowId::arrow_from_slice(&row_ids),
        times
            .iter()
            .map(|t| (*t.timeline().name(), t.clone()))
            .collect(),
        std::iter::once((column.descriptor, column.list_array)).collect(),
    )
}

fn rerr(e: impl std::fmt::Display) -> ProcessError {
    ProcessError::Model(format!("rerun: {e}"))
}

/// The timing file beside a recording: `run.rrd` -> `run.timing.rrd`.
pub fn timing_file(record: &std::path::Path) -> PathBuf {
    record.with_extension("timing.rrd")
}

/// The recording's two streams and the files they close.
struct Streams {
    /// The flight (frames, events, configuration, blueprint).
    flight: RecordingStream,
    /// The wall-clock data, the same recording in a file of its own.
    timing: RecordingStream,
    closed: Vec<sink::RrdFileClosed>,
}

/// One stream of the run's recording (its id), to `file` and/or the viewer at `grpc_url`.
fn open_stream(
    run_id: &str,
    file: Option<&std::path::Path>,
    grpc_url: Option<&str>,
    compression: sink::Compression,
    flight: bool,
) -> Result<(RecordingStream, Option<sink::RrdFileClosed>), ProcessError> {
    let mut builder = rerun::RecordingStreamBuilder::new("hil").recording_id(run_id);
    if flight {
        // Every row logged (the rare events) is a chunk of its own: chunks do not follow
        // the batcher's clock. The frames are sent as chunks of fixed frame counts.
        builder = builder.with_blueprint(blueprint::layout()).batcher_config(
            rerun::log::ChunkBatcherConfig {
                flush_num_rows: 0,
                ..rerun::log::ChunkBatcherConfig::DEFAULT
            },
        );
    }
    let (file, closed) = match file {
        Some(p) => {
            let (f, closed) = sink::RrdFile::create(p, compression).map_err(rerr)?;
            (Some(f), Some(closed))
        }
        None => (None, None),
    };
    let grpc = match grpc_url {
        Some(u) => Some(rerun::sink::GrpcSink::new(
            u.parse().map_err(|e| rerr(format!("--connect {u}: {e}")))?,
        )),
        None => None,
    };
    let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
    if let Some(f) = file {
        sinks.push(Box::new(f));
    }
    if let Some(g) = grpc {
        sinks.push(Box::new(g));
    }
    let sink: Box<dyn LogSink> = match sinks.len() {
        0 => {
            return Err(ProcessError::Config(
                "nothing to record to: give --record, --spawn or --connect".into(),
            ));
        }
        1 => sinks.remove(0),
        _ => Box::new(MultiSink::new(sinks)),
    };
    // rerun's `set_sinks` takes only its own sinks: the stream starts buffered (the
    // blueprint waits there) and the buffer goes to the sinks when they are set.
    let stream = builder.buffered().map_err(rerr)?;
    stream.set_sink(sink);
    Ok((stream, closed))
}

fn open_streams(ctx: &Ctx, sink: &SinkArgs) -> Result<Streams, ProcessError> {
    let run_id = ctx.endpoint.domain().run_id().to_string();
    let grpc_url = if sink.spawn {
        let opts = rerun::SpawnOptions {
            extra_args: vec!["--bind".into(), "127.0.0.1".into()],
            ..Default::default()
        };
        let info = rerun::spawn(&opts).map_err(rerr)?;
        Some(format!("rerun+http://127.0.0.1:{}/proxy", info.port))
    } else {
        sink.connect.clone()
    };
    let timing_path = sink.record.as_deref().map(timing_file);
    let (flight, c1) = open_stream(
        &run_id,
        sink.record.as_deref(),
        grpc_url.as_deref(),
        sink.compression,
        true,
    )?;
    let (timing, c2) = open_stream(
        &run_id,
        timing_path.as_deref(),
        grpc_url.as_deref(),
        sink.compression,
        false,
    )?;
    Ok(Streams {
        flight,
        timing,
        closed: c1.into_iter().chain(c2).collect(),
    })
}

/// Record the run until every topic has delivered its FINAL marker and the launcher says
/// STOP (or a signal arrives: what was received so far is flushed and the file closed).
pub fn run(ctx: &mut Ctx, sink: &SinkArgs) -> Result<Outcome, ProcessError> {
    // The stream first: the launcher starts the frames once every port is subscribed, so
    // rerun's start-up (threads, file) is over before frame 0.
    stay_off_the_chain(ctx);
    keep_freed_memory();
    let Streams {
        flight: rec,
        timing,
        closed,
    } = open_streams(ctx, sink)?;
    let s = ctx.scenario.clone();
    let schedule = Schedule::of(&s);
    let mut monitor = Monitor::open(&ctx.endpoint, &schedule)?;
    // `hil sim` sends its frames in batches; a run never does, and the port costs nothing.
    monitor.accept_sim_frames(&ctx.endpoint)?;
    let mut w = FrameWriter::new(rec, &s)?.with_timing(timing);
    let mut last_flush = Instant::now();
    // A viewer watching live, or a real-time run, also gets what arrived every 250 ms;
    // a lockstep recording to a file only by frame count, so its chunks do not follow the
    // wall clock.
    let flush_by_clock =
        ctx.mode() == scenario::Mode::Realtime || sink.spawn || sink.connect.is_some();
    ctx.wait_start()?;
    let mut stop_seen = false;
    loop {
        // After a STOP (or once everything arrived), one more full drain: samples sent
        // before it are not lost, and frames still waiting are rebuilt.
        let closing = stop_seen || monitor.all_final();
        if closing {
            monitor.close();
        }
        let got = monitor.poll(&mut w)?;
        if let Some(e) = w.error.take() {
            return Err(e);
        }
        if flush_by_clock && last_flush.elapsed() > Duration::from_millis(250) {
            w.flush()?;
            last_flush = Instant::now();
        }
        if closing || runtime::signals::stop_requested() {
            break;
        }
        while let Some(c) = ctx.control.try_recv()? {
            stop_seen |= c.command == ipc::RunControl::STOP;
        }
        if !got {
            // On the control topic: STOP (sent after the last FINAL marker) wakes it at
            // once; a plain sleep left the end of a run up to 1 ms later.
            ctx.control.wait(Duration::from_millis(1))?;
        }
    }
    w.flush()?;
    // Everything is read: the subscribers go now, while rerun's threads encode the last
    // chunks (dropping them took 1.3-1.9 ms of the main thread, after the file).
    let seen = *monitor.seen();
    let frames_dropped = monitor.frames_dropped();
    let complete = monitor.all_final();
    drop(monitor);
    w.rec.flush_blocking().map_err(rerr)?;
    if let Some(t) = &w.timing {
        t.flush_blocking().map_err(rerr)?;
    }
    let rows = w.rows;
    let stats_samples = w.stats_samples;
    let misses_logged = w.misses_logged;
    // Dropping the stream closes the file (its footer); a write that failed fails the run.
    drop(w);
    for c in closed {
        c.wait(Duration::from_secs(30)).map_err(rerr)?;
    }
    let interrupted = runtime::signals::stop_requested();
    if !stop_seen && !interrupted {
        ctx.wait_stop(Duration::from_secs(10))?;
    }
    let mut samples_per_topic = by_topic_name(seen.iter().map(|t| t.count));
    samples_per_topic.insert("stats".into(), stats_samples);
    let gaps: u64 = seen.iter().map(|t| t.gaps).sum();
    Ok(Outcome {
        frames: rows,
        inbox: InboxCounters::default(),
        extra: StageReport::Recorder(RecorderReport {
            samples_per_topic,
            dropped: frames_dropped + gaps,
            frames_dropped,
            gaps_per_topic: by_topic_name(seen.iter().map(|t| t.gaps)),
            rows,
            deadline_misses_logged: misses_logged,
            complete,
            file: sink.record.as_ref().map(|p| p.display().to_string()),
            timing_file: sink
                .record
                .as_deref()
                .map(|p| timing_file(p).display().to_string()),
        }),
    })
}

/// What the recording holds once, before the frames: the configuration, the damage
/// events and the surface limits.
fn log_static(rec: &RecordingStream, s: &scenario::Scenario) -> Result<(), ProcessError> {
    let dt = s.base_period_s();
    rec.log_static("config", &TextDocument::new(s.to_toml()))
        .map_err(rerr)?;
    for d in &s.damage {
        rec.set_duration_secs("sim_time", d.at_s);
        rec.set_time_sequence("frame", (d.at_s / dt).round() as i64);
        let what: Vec<String> = [
            ("elevator", d.elevator),
            ("aileron", d.aileron),
            ("rudder", d.rudder),
        ]
        .iter()
        .filter_map(|(n, f)| f.map(|f| format!("{n} {:.0} %", 100.0 * f)))
        .collect();
        rec.log(
            "events/damage",
            &TextLog::new(format!("damage at {:.3} s: {}", d.at_s, what.join(", "))),
        )
        .map_err(rerr)?;
    }
    let end_t = s.duration_s;
    let rate_limits = report::metrics::rate_limits_in_force(s);
    for (name, limit) in SURFACES.iter().zip(rate_limits) {
        if let Some(v) = limit {
            limit_line(
                rec,
                format!("surfaces/abs_rate_deg_s/limit_{name}"),
                v,
                end_t,
            )?;
        }
    }
    for (i, name) in SURFACES.iter().enumerate() {
        let (lo, hi) = CONTROL_LIMITS.range[i + 1];
        for (which, v) in [("limit_min", lo), ("limit_max", hi)] {
            limit_line(rec, format!("surfaces/{name}_deg/{which}"), v, end_t)?;
        }
    }
    Ok(())
}

/// A limit as a line of value `v` over the whole run (two points: at 0 and at `end_t`).
fn limit_line(rec: &RecordingStream, path: String, v: f64, end_t: f64) -> Result<(), ProcessError> {
    let times = [TimeColumn::new_duration_secs("sim_time", [0.0, end_t])];
    rec.send_columns(
        path,
        times,
        Scalars::new([v, v])
            .columns_of_unit_batches()
            .map_err(rerr)?,
    )
    .map_err(rerr)?;
    Ok(())
}

/// The recorder's side of the monitor: frames into column buffers, misses and stats
/// logged as they come. The first rerun error is kept and ends the run. Public so the
/// write path can be measured without a run (`cargo bench -p recorder`).
pub struct FrameWriter {
    rec: RecordingStream,
    /// Where the wall-clock data goes (latency per second, deadline misses): the timing
    /// file's stream, or `rec` when there is none.
    timing: Option<RecordingStream>,
    /// Base-frame series.
    frames: Columns<BaseFrame>,
    /// Controller-frame series.
    ctrl: Columns<ControllerFrame>,
    /// Oscillation-detector windows.
    windows: Columns<[WindowPeak; 3]>,
    /// The surface instruments' state: the positions and command before, the limits the
    /// command rate is compared with, the detectors and which have flagged a limit cycle.
    last_pos: Option<[f64; 3]>,
    last_cmd: Option<[f64; 3]>,
    period_s: f64,
    reference_rate_limit: [f64; 3],
    detectors: [report::oscillation::Detector; 3],
    limit_cycle: [bool; 3],
    /// Base frames sent to rerun.
    rows: u64,
    /// Base frames of the whole run.
    frames_total: u64,
    ame: AmeMeter,
    dt_s: f64,
    /// x1d [deg] in force (it changes on controller frames).
    reference: [f64; 3],
    /// An external controller's run: the scenario's x1d per controller step [deg], which
    /// the tracking entities show (as the summary measures them); what the controller
    /// reports stays in its own `controller/` entities, its view.
    scenario_reference: Option<Vec<[f64; 3]>>,
    decimation: u64,
    wall_offset_s: f64,
    stats_samples: u64,
    misses_logged: u64,
    error: Option<ProcessError>,
}

impl FrameWriter {
    /// Base frames buffered before the recorder sends them (one chunk per entity).
    pub const FLUSH_ROWS: usize = 5000;
    /// At most this many base frames are left to send once the last frame arrived: they
    /// are encoded while the run waits for the file (5000 rows took 3-8 ms of `hil sim`'s
    /// recorded case1 after its last frame). One chunk more per run.
    pub const TAIL_ROWS: u64 = 1000;

    /// A writer of `scenario`'s frames into `rec`. What is logged once (the configuration,
    /// damage events, surface limits, the series' legends) is logged now.
    pub fn new(rec: RecordingStream, scenario: &scenario::Scenario) -> Result<Self, ProcessError> {
        let trim = scenario
            .trim()
            .map_err(|e| ProcessError::Model(format!("initial trim: {e}")))?;
        log_static(&rec, scenario)?;
        for (path, names) in layout::all() {
            // Each group's series names, once: the viewer's legend.
            rec.log_static(path, &SeriesLines::new().with_names(names.iter().copied()))
                .map_err(rerr)?;
        }
        // Wall-clock time of a frame: its state's CLOCK_MONOTONIC publish time, moved to
        // the Unix epoch with one offset taken now.
        let epoch_now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        Ok(Self {
            rec,
            timing: None,
            frames: Columns::new(&layout::FRAME_GROUPS),
            ctrl: Columns::new(&layout::CTRL_GROUPS),
            windows: Columns::new(&layout::WINDOW_GROUPS),
            last_pos: None,
            last_cmd: None,
            period_s: scenario.rates.controller_period_s,
            reference_rate_limit: report::metrics::reference_rate_limits(scenario),
            // The same detectors as the summary's (report::metrics), so the recording
            // shows the windows behind its figures.
            detectors: std::array::from_fn(|_| {
                report::oscillation::Detector::new(
                    scenario.base_period_s(),
                    scenario.decimation() as usize,
                )
            }),
            limit_cycle: [false; 3],
            rows: 0,
            frames_total: scenario.frames(),
            ame: AmeMeter::new(scenario, trim.control.throttle),
            dt_s: scenario.base_period_s(),
            reference: trim.slow_state().map(|v| v * RAD_TO_DEG),
            scenario_reference: (scenario.pipeline.controller
                == scenario::ControllerSlot::External)
                .then(|| {
                    reference::Reference::of_run(scenario, &trim.state)
                        .into_iter()
                        .map(|p| p.filtered_rad.map(|v| v * RAD_TO_DEG))
                        .collect()
                }),
            decimation: scenario.decimation().max(1),
            wall_offset_s: epoch_now - ipc::clock::monotonic_ns() as f64 * 1e-9,
            stats_samples: 0,
            misses_logged: 0,
            error: None,
        })
    }

    /// Send the wall-clock data (latency per second, deadline misses) to `timing`
    /// instead: the run's flight then stays in a recording of its own that is the same
    /// from run to run in lockstep.
    pub fn with_timing(mut self, timing: RecordingStream) -> Self {
        self.timing = Some(timing);
        self
    }

    fn timing_stream(&self) -> &RecordingStream {
        self.timing.as_ref().unwrap_or(&self.rec)
    }

    /// Base frames buffered and not yet sent.
    pub fn buffered(&self) -> usize {
        self.frames.len()
    }

    /// Whether the buffered frames should be sent now: [`Self::FLUSH_ROWS`] of them, or
    /// [`Self::TAIL_ROWS`] of them with no more than that left to come.
    pub fn flush_due(&self) -> bool {
        flush_due(self.frames.len() as u64, self.rows, self.frames_total)
    }

    /// Base frames sent to rerun.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The stream written to.
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// Send both rates' buffered columns (and the detector windows').
    pub fn flush(&mut self) -> Result<(), ProcessError> {
        self.rows += self.frames.flush(&self.rec).map_err(rerr)?;
        self.ctrl.flush(&self.rec).map_err(rerr)?;
        self.windows.flush(&self.rec).map_err(rerr)?;
        Ok(())
    }

    /// The detectors' windows and limit cycles for a frame's surface positions.
    fn oscillation(&mut self, t_s: f64, frame: u64, wall_s: f64, pos: [f64; 3]) {
        let peaks = [0, 1, 2].map(|i| self.detectors[i].push(pos[i]));
        let [Some(e), Some(a), Some(r)] = peaks else {
            return;
        };
        let w = [e, a, r];
        self.windows.push(t_s, frame, wall_s, &w);
        for i in 0..3 {
            if !w[i].limit_cycle || self.limit_cycle[i] {
                continue;
            }
            self.limit_cycle[i] = true;
            self.rec.set_duration_secs("sim_time", t_s);
            self.rec.set_time_sequence("frame", frame as i64);
            let text = format!(
                "{} limit cycle: {:.1} deg at {:.1} Hz in the window ending at {:.2} s",
                SURFACES[i], w[i].amplitude_deg, w[i].frequency_hz, t_s
            );
            let r = self
                .rec
                .log(
                    "events/limit_cycle",
                    &TextLog::new(text).with_level(rerun::TextLogLevel::WARN),
                )
                .map_err(rerr);
            self.keep(r);
        }
    }

    fn keep(&mut self, r: Result<(), ProcessError>) {
        if let Err(e) = r
            && self.error.is_none()
        {
            self.error = Some(e);
        }
    }
}

impl Observer for FrameWriter {
    fn stats(&mut self, st: &ProcessStats) {
        self.stats_samples += 1;
        let r = log_stats(self.timing_stream(), st);
        self.keep(r);
    }

    fn miss(&mut self, m: &Miss) {
        self.misses_logged += 1;
        let timing = self.timing_stream();
        timing.set_duration_secs("sim_time", m.frame as f64 * self.dt_s);
        timing.set_time_sequence("frame", m.frame as i64);
        let r = timing
            .log(
                "events/deadline_miss",
                &TextLog::new(format!(
                    "deadline miss at frame {} [{}]: {}",
                    m.frame, m.cause, m.explanation
                ))
                .with_level(rerun::TextLogLevel::WARN),
            )
            .map_err(rerr);
        self.keep(r);
    }

    fn frame(&mut self, f: &Rebuilt) {
        let r = &f.record;
        let k = r.frame;
        let t = k as f64 * self.dt_s;
        let x = &r.state;
        let wall = f.published_ns as f64 * 1e-9 + self.wall_offset_s;
        if let Some(c) = &r.controller {
            self.reference = match &self.scenario_reference {
                Some(refs) => refs
                    .get((k / self.decimation) as usize)
                    .copied()
                    .unwrap_or(self.reference),
                None => c.reference_rad.map(|v| v * RAD_TO_DEG),
            };
            let cmd = [
                c.command.elevator_deg,
                c.command.aileron_deg,
                c.command.rudder_deg,
            ];
            let over = self.last_cmd.map_or([0.0; 3], |l| {
                [0, 1, 2]
                    .map(|i| ((cmd[i] - l[i]) / self.period_s).abs() / self.reference_rate_limit[i])
            });
            self.last_cmd = Some(cmd);
            self.ame.push(r);
            let input = ControllerFrame {
                output: *c,
                ame_pct: self.ame.percent(),
                command_rate_over_limit: over,
            };
            self.ctrl.push(t, k, wall, &input);
        }
        let y = r.measured.map_or([f64::NAN; 3], |y| {
            [y[idx::ALPHA_RAD], y[idx::BETA_RAD], y[idx::PHI_RAD]].map(|v| v * RAD_TO_DEG)
        });
        let pos = [
            r.surfaces.elevator_deg,
            r.surfaces.aileron_deg,
            r.surfaces.rudder_deg,
        ];
        let rate = self.last_pos.map_or([0.0; 3], |l| {
            [0, 1, 2].map(|i| ((pos[i] - l[i]) / self.dt_s).abs())
        });
        self.last_pos = Some(pos);
        let input = BaseFrame {
            state: *x,
            reference_deg: self.reference,
            measured_deg: y,
            command: r.command,
            surfaces: r.surfaces,
            abs_rate_deg_s: rate,
        };
        self.frames.push(t, k, wall, &input);
        self.oscillation(t, k, wall, pos);
        // Chunks end at fixed frames, however the frames arrived: a lockstep recording's
        // chunks are the same run after run (`rerun rrd compare`).
        if self.flush_due() {
            let r = self.flush();
            self.keep(r);
        }
    }
}

/// Keep freed memory in the heap for reuse. Every flush allocates and frees buffers of
/// hundreds of kilobytes (the columns, rerun's chunks, the encoder's output): above
/// glibc's mmap threshold each was a new mapping, faulted in page by page and unmapped
/// again. With this, the recorder of a case1 `hil sim` used 40-49 ms of CPU instead of
/// 43-58 ms (medians 44 and 49 ms, eight alternating runs). The heap stays near the run's
/// peak (about 27 MB).
fn keep_freed_memory() {
    // SAFETY: mallopt only sets allocator parameters; it is called before the threads of
    // the stream start, and glibc serialises it against allocations anyway.
    // 32 MB is glibc's largest mmap threshold; a refused setting just leaves the default.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
        libc::mallopt(libc::M_TOP_PAD, 16 << 20);
    }
}

/// In real-time mode, keep off the chain's cores: take the first allowed core none of the
/// four processes is pinned to.
fn stay_off_the_chain(ctx: &Ctx) {
    if ctx.mode() != scenario::Mode::Realtime {
        return;
    }
    let used = &ctx.scenario.pipeline.realtime.cores;
    let taken: Vec<usize> = Process::CHAIN.iter().filter_map(|p| used.get(*p)).collect();
    if let Some(c) = runtime::sched::free_core(&taken) {
        runtime::sched::pin(c);
    }
}

fn log_stats(rec: &RecordingStream, st: &ProcessStats) -> Result<(), ProcessError> {
    rec.set_duration_secs("sim_time", st.header.sim_time_s);
    rec.set_time_sequence("frame", st.header.frame as i64);
    for l in st
        .lines
        .iter()
        .filter(|l| (l.measurement as usize) < latency::MEASUREMENTS.len())
    {
        if l.count == 0 {
            continue;
        }
        let name = latency::MEASUREMENTS[l.measurement as usize].0;
        for (what, v) in [
            ("p50_us", l.p50),
            ("p99_us", l.p99),
            ("p999_us", l.p999),
            ("max_us", l.max),
        ] {
            rec.log(
                format!("latency/{name}/{what}"),
                &Scalars::single(v as f64 / 1e3),
            )
            .map_err(rerr)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{FrameWriter, flush_due};

    /// The frames sent in one go, as the recorder's loop sends them: it checks after
    /// every frame here.
    fn chunks(total: u64) -> Vec<u64> {
        let (mut buffered, mut sent, mut out) = (0, 0, Vec::new());
        for _ in 0..total {
            buffered += 1;
            if flush_due(buffered, sent, total) {
                out.push(buffered);
                sent += buffered;
                buffered = 0;
            }
        }
        if buffered > 0 {
            out.push(buffered);
        }
        out
    }

    #[test]
    fn the_last_chunk_of_a_run_is_small() {
        // case1: 15 000 frames.
        assert_eq!(chunks(15_000), [5000, 5000, 4000, 1000]);
        // A multiple of the chunk plus the tail: no extra chunk.
        assert_eq!(chunks(6000), [5000, 1000]);
        assert_eq!(chunks(800), [800]);
        assert_eq!(chunks(1001), [1000, 1]);
        assert_eq!(chunks(2500), [1500, 1000]);
        let long = chunks(60_001);
        assert_eq!(long.iter().sum::<u64>(), 60_001);
        assert!(long.iter().all(|c| *c <= FrameWriter::FLUSH_ROWS as u64));
        assert!(*long.last().unwrap_or(&0) <= FrameWriter::TAIL_ROWS);
    }
}
