//! Latency, jitter and compute time of a run, from the timing fields the processes put in
//! their samples: every sample is recorded (no sampling) into an HdrHistogram at 1 ns
//! resolution over 1 ns .. 10 s with 3 significant digits.

use hdrhistogram::Histogram;
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::serialization::interval_log::IntervalLogWriterBuilder;
use ipc::{Command, Measurement, PlantState, Surfaces, flags, measurement as m};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

/// Highest trackable value [ns]: 10 s.
pub const MAX_NS: u64 = 10_000_000_000;

/// The measurements, in report order (shared with the processes' stats).
pub use ipc::MEASUREMENTS;

/// Percentiles of one measurement [ns].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub struct Percentiles {
    /// Samples recorded.
    pub count: u64,
    /// Median.
    pub p50: u64,
    /// 90th percentile.
    pub p90: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// 99.99th percentile.
    pub p9999: u64,
    /// Largest value.
    pub max: u64,
}

impl Percentiles {
    /// From a histogram.
    pub fn of(h: &Histogram<u64>) -> Self {
        if h.is_empty() {
            return Self::default();
        }
        Self {
            count: h.len(),
            p50: h.value_at_quantile(0.5),
            p90: h.value_at_quantile(0.9),
            p99: h.value_at_quantile(0.99),
            p999: h.value_at_quantile(0.999),
            p9999: h.value_at_quantile(0.9999),
            max: h.max(),
        }
    }
}

/// One histogram per measurement, and optionally its interval log.
pub struct Latency {
    hist: Vec<Histogram<u64>>,
    realtime: bool,
    logs: Option<IntervalLogs>,
}

/// The `DIR/latency/<measurement>.hlog` files: the standard HdrHistogram interval log (V2
/// deflate, base64), one interval per simulated second, untagged, so HdrHistogram's own
/// tools (the Java `HistogramLogProcessor`, Python `hdrh`) read them.
struct IntervalLogs {
    files: Vec<Option<std::io::BufWriter<std::fs::File>>>,
    paths: Vec<std::path::PathBuf>,
    interval: Vec<Histogram<u64>>,
    current: Vec<u64>,
    dt_s: f64,
    serializer: V2DeflateSerializer,
    error: Option<String>,
}

impl IntervalLogs {
    fn open(dir: &Path, dt_s: f64) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        Ok(Self {
            files: MEASUREMENTS.iter().map(|_| None).collect(),
            paths: MEASUREMENTS
                .iter()
                .map(|(n, _)| dir.join(format!("{n}.hlog")))
                .collect(),
            interval: MEASUREMENTS.iter().map(|_| new_hist()).collect(),
            current: vec![0; MEASUREMENTS.len()],
            dt_s,
            serializer: V2DeflateSerializer::new(),
            error: None,
        })
    }

    fn record(&mut self, i: usize, v: u64, frame: u64) {
        let second = (frame as f64 * self.dt_s).floor() as u64;
        while self.current[i] < second {
            self.write(i);
            self.current[i] += 1;
        }
        self.interval[i].saturating_record(v);
    }

    /// Write measurement `i`'s current interval (if it has samples) and start the next.
    fn write(&mut self, i: usize) {
        if self.interval[i].is_empty() || self.error.is_some() {
            self.interval[i].reset();
            return;
        }
        let start = Duration::from_secs(self.current[i]);
        let result = (|| -> Result<(), String> {
            if self.files[i].is_none() {
                let f = std::fs::File::create(&self.paths[i]).map_err(|e| e.to_string())?;
                let mut w = std::io::BufWriter::new(f);
                let now = std::time::SystemTime::now();
                IntervalLogWriterBuilder::new()
                    .add_comment(&format!("hil latency log: {} [ns]", MEASUREMENTS[i].1))
                    .add_comment("one interval per simulated second; timestamps are seconds from the run's start")
                    .with_start_time(now)
                    .with_base_time(now)
                    .begin_log_with(&mut w, &mut self.serializer)
                    .map_err(|e| e.to_string())?;
                self.files[i] = Some(w);
            }
            let Some(w) = self.files[i].as_mut() else {
                return Ok(());
            };
            IntervalLogWriterBuilder::new()
                .begin_log_with(w, &mut self.serializer)
                .map_err(|e| e.to_string())?
                .write_histogram(&self.interval[i], start, Duration::from_secs(1), None)
                .map_err(|e| e.to_string())
        })();
        if let Err(e) = result {
            self.error = Some(format!("{}: {e}", self.paths[i].display()));
        }
        self.interval[i].reset();
    }

    fn finish(&mut self) -> Result<Vec<std::path::PathBuf>, String> {
        for i in 0..MEASUREMENTS.len() {
            self.write(i);
        }
        for w in self.files.iter_mut().flatten() {
            if let Err(e) = std::io::Write::flush(w) {
                self.error.get_or_insert(e.to_string());
            }
        }
        match self.error.take() {
            Some(e) => Err(e),
            None => Ok(self
                .paths
                .iter()
                .zip(&self.files)
                .filter(|(_, f)| f.is_some())
                .map(|(p, _)| p.clone())
                .collect()),
        }
    }
}

fn new_hist() -> Histogram<u64> {
    Histogram::new_with_bounds(1, MAX_NS, 3).expect("valid histogram bounds")
}

impl Latency {
    /// Empty histograms; the wake-up lateness only counts in real-time mode. With
    /// `log_dir`, every measurement also gets an interval log there.
    pub fn new(realtime: bool, log_dir: Option<(&Path, f64)>) -> std::io::Result<Self> {
        Ok(Self {
            hist: MEASUREMENTS.iter().map(|_| new_hist()).collect(),
            realtime,
            logs: log_dir
                .map(|(d, dt)| IntervalLogs::open(d, dt))
                .transpose()?,
        })
    }

    fn rec(&mut self, i: u32, v: u64, frame: u64) {
        // Values above 10 s are clamped to it (and still counted); 0 is recorded as 1 ns.
        let v = v.max(1);
        self.hist[i as usize].saturating_record(v);
        if let Some(l) = &mut self.logs {
            l.record(i as usize, v, frame);
        }
    }

    /// Write the last intervals and close the logs; returns the files written.
    pub fn finish_logs(&mut self) -> Result<Vec<std::path::PathBuf>, String> {
        self.logs
            .as_mut()
            .map_or(Ok(Vec::new()), IntervalLogs::finish)
    }

    /// A plant state: carries frame k-1's hop, turnaround and compute, and frame k's
    /// wake-up lateness. The first state has no previous frame.
    pub fn plant(&mut self, s: &PlantState) {
        let k = s.header.frame;
        if k > 0 {
            if s.flags & flags::PREV_MISSED == 0 {
                self.rec(m::HOP_ACTUATOR_PLANT, s.hop_in_prev_ns, k - 1);
                self.rec(m::TURNAROUND, s.turnaround_prev_ns, k - 1);
            }
            self.rec(m::COMPUTE_PLANT, s.compute_prev_ns, k - 1);
        }
        if self.realtime && s.flags & flags::FINAL == 0 {
            self.rec(m::WAKE_LATE_PLANT, s.wake_late_ns, k);
        }
    }

    /// A measurement (not the FINAL marker).
    pub fn sensor(&mut self, meas: &Measurement) {
        let k = meas.header.frame;
        self.rec(m::HOP_PLANT_SENSOR, meas.hop_in_ns, k);
        self.rec(m::COMPUTE_SENSOR, meas.compute_ns, k);
    }

    /// A command (not the FINAL marker).
    pub fn controller(&mut self, c: &Command) {
        let k = c.header.frame;
        self.rec(m::HOP_SENSOR_CONTROLLER, c.hop_in_ns, k);
        if c.flags & flags::FRESH != 0 {
            self.rec(m::COMPUTE_CONTROLLER, c.compute_ns, k);
        }
    }

    /// Surface positions (not the FINAL marker). Only positions made on receipt of a
    /// command carry a controller -> actuator hop (in lockstep: controller frames).
    pub fn actuator(&mut self, s: &Surfaces) {
        let k = s.header.frame;
        if s.flags & flags::COMMAND_RECEIVED != 0 {
            self.rec(m::HOP_CONTROLLER_ACTUATOR, s.hop_in_ns, k);
        }
        self.rec(m::COMPUTE_ACTUATOR, s.compute_ns, k);
    }

    /// Percentiles of every measurement with samples.
    pub fn summary(&self) -> BTreeMap<&'static str, Percentiles> {
        MEASUREMENTS
            .iter()
            .zip(&self.hist)
            .filter(|(_, h)| !h.is_empty())
            .map(|((n, _), h)| (*n, Percentiles::of(h)))
            .collect()
    }

    /// The histograms, in [`MEASUREMENTS`] order.
    pub fn histograms(&self) -> &[Histogram<u64>] {
        &self.hist
    }
}

/// The latency table `hil run` prints: a row a measurement, in microseconds.
pub fn table(summary: &BTreeMap<&'static str, Percentiles>) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{:<24} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "latency [us]", "p50", "p90", "p99", "p99.9", "p99.99", "max", "count"
    );
    let us = |v: u64| format!("{:.1}", v as f64 / 1e3);
    for (name, _) in MEASUREMENTS {
        if let Some(p) = summary.get(name) {
            let _ = writeln!(
                o,
                "{name:<24} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
                us(p.p50),
                us(p.p90),
                us(p.p99),
                us(p.p999),
                us(p.p9999),
                us(p.max),
                p.count
            );
        }
    }
    o
}
