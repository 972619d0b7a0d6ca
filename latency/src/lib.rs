//! The latency measurements of a run, in one place: their names and ids (the ids travel in
//! the processes' stats samples), the histogram every one is recorded in (HdrHistogram,
//! 1 ns .. 10 s, 3 significant digits: every sample, no sampling), percentiles, the
//! standard interval logs, and the table `hil run` prints. Plain library, no IPC: what a
//! sample's timing fields mean is the monitor's business.
#![warn(missing_docs)]

pub use hdrhistogram::Histogram;
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::serialization::interval_log::IntervalLogWriterBuilder;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Highest trackable value [ns]: 10 s. Larger values are clamped to it and still counted.
pub const MAX_NS: u64 = 10_000_000_000;

/// Significant digits of every histogram.
pub const SIGNIFICANT_DIGITS: u8 = 3;

/// The histogram every measurement is recorded in: 1 ns .. [`MAX_NS`], 3 digits.
pub fn histogram() -> Histogram<u64> {
    // The bounds are constants that satisfy hdrhistogram's preconditions (1 <= low,
    // high >= 2 low, digits <= 5), so this cannot fail.
    Histogram::new_with_bounds(1, MAX_NS, SIGNIFICANT_DIGITS).expect("constant valid bounds")
}

/// `h` (values in ns) as counts per whole microsecond, `[us, count]` for each microsecond
/// that has samples, ascending: the 1 us resolution of cyclictest's histograms, so the
/// chain's and the machine's figures read alike. A bucket goes to the microsecond of its
/// highest equivalent value (floored): never earlier than its samples. Above about 2 ms
/// HdrHistogram's buckets (3 significant digits) are wider than a microsecond; their
/// samples then sit at one microsecond per bucket.
pub fn microsecond_counts(h: &Histogram<u64>) -> Vec<[u64; 2]> {
    let mut out: Vec<[u64; 2]> = Vec::new();
    for v in h.iter_recorded() {
        let us = v.value_iterated_to() / 1000;
        let n = v.count_at_value();
        match out.last_mut() {
            Some(last) if last[0] == us => last[1] += n,
            _ => out.push([us, n]),
        }
    }
    out
}

/// The latency measurements of a run, `(name, what)`; their index is the measurement's id
/// (see [`id`]), as carried in the processes' stats samples.
pub const MEASUREMENTS: [(&str, &str); 16] = [
    (
        "hop_plant_sensor",
        "plant -> sensor: receive minus publish time",
    ),
    ("hop_sensor_controller", "sensor -> controller"),
    ("hop_controller_actuator", "controller -> actuator"),
    ("hop_actuator_plant", "actuator -> plant"),
    (
        "turnaround",
        "plant publishes x(t_k) -> plant receives frame k's positions",
    ),
    ("compute_plant", "plant: RK4 step and envelope check"),
    ("compute_sensor", "sensor: one measurement"),
    (
        "compute_controller",
        "controller: one control-law step (controller frames)",
    ),
    ("compute_actuator", "actuator: one frame"),
    (
        "wake_late_plant",
        "plant: wake-up lateness against t0 + k dt (real-time mode)",
    ),
    (
        "hop_sensor_link",
        "plant host: sensor -> link (controller on another host)",
    ),
    (
        "link_rtt",
        "plant host's clock: link sends frame k's measurement -> receives its command",
    ),
    (
        "link_network",
        "link_rtt minus the controller host's own time: the network, both ways",
    ),
    ("hop_link_controller", "controller host: link -> controller"),
    ("hop_controller_link", "controller host: controller -> link"),
    ("hop_link_actuator", "plant host: link -> actuator"),
];

/// Where a measurement is taken when the controller is on another host: `plant host`,
/// `controller host`, or `both` (a round trip on the plant host's clock).
pub fn host_of(name: &str) -> &'static str {
    match name {
        "hop_link_controller" | "hop_controller_link" | "compute_controller" => "controller host",
        "link_rtt" | "link_network" => "both",
        _ => "plant host",
    }
}

/// Ids of [`MEASUREMENTS`].
pub mod id {
    /// plant -> sensor hop.
    pub const HOP_PLANT_SENSOR: u32 = 0;
    /// sensor -> controller hop.
    pub const HOP_SENSOR_CONTROLLER: u32 = 1;
    /// controller -> actuator hop.
    pub const HOP_CONTROLLER_ACTUATOR: u32 = 2;
    /// actuator -> plant hop.
    pub const HOP_ACTUATOR_PLANT: u32 = 3;
    /// Frame turnaround.
    pub const TURNAROUND: u32 = 4;
    /// Plant compute.
    pub const COMPUTE_PLANT: u32 = 5;
    /// Sensor compute.
    pub const COMPUTE_SENSOR: u32 = 6;
    /// Controller compute.
    pub const COMPUTE_CONTROLLER: u32 = 7;
    /// Actuator compute.
    pub const COMPUTE_ACTUATOR: u32 = 8;
    /// Plant wake-up lateness.
    pub const WAKE_LATE_PLANT: u32 = 9;
    /// sensor -> plant host's link hop.
    pub const HOP_SENSOR_LINK: u32 = 10;
    /// Link round trip, on the plant host's clock.
    pub const LINK_RTT: u32 = 11;
    /// Link round trip less the controller host's own time.
    pub const LINK_NETWORK: u32 = 12;
    /// controller host: link -> controller hop.
    pub const HOP_LINK_CONTROLLER: u32 = 13;
    /// controller host: controller -> link hop.
    pub const HOP_CONTROLLER_LINK: u32 = 14;
    /// plant host: link -> actuator hop.
    pub const HOP_LINK_ACTUATOR: u32 = 15;
}

/// Percentiles of one measurement [ns].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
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

/// One histogram per measurement over the whole run, and optionally its interval log.
pub struct Latency {
    hist: Vec<Histogram<u64>>,
    logs: Option<IntervalLogs>,
}

impl Latency {
    /// Empty histograms. With `log_dir` (and the base period), every measurement also gets
    /// an interval log there.
    pub fn new(log_dir: Option<(&Path, f64)>) -> std::io::Result<Self> {
        Ok(Self {
            hist: MEASUREMENTS.iter().map(|_| histogram()).collect(),
            logs: log_dir
                .map(|(d, dt)| IntervalLogs::open(d, dt))
                .transpose()?,
        })
    }

    /// Record value `v` [ns] of measurement `id`, made in frame `frame`. Values above 10 s
    /// are clamped to it (and still counted); 0 is recorded as 1 ns.
    pub fn record(&mut self, id: u32, v: u64, frame: u64) {
        let v = v.max(1);
        let i = id as usize;
        if let Some(h) = self.hist.get_mut(i) {
            h.saturating_record(v);
            if let Some(l) = &mut self.logs {
                l.record(i, v, frame);
            }
        }
    }

    /// Write the last intervals and close the logs; returns the files written.
    pub fn finish_logs(&mut self) -> Result<Vec<PathBuf>, LogWriteError> {
        self.logs
            .as_mut()
            .map_or(Ok(Vec::new()), IntervalLogs::finish)
    }

    /// Percentiles of every measurement with samples, by name.
    pub fn summary(&self) -> BTreeMap<String, Percentiles> {
        MEASUREMENTS
            .iter()
            .zip(&self.hist)
            .filter(|(_, h)| !h.is_empty())
            .map(|((n, _), h)| (n.to_string(), Percentiles::of(h)))
            .collect()
    }

    /// The histograms, in [`MEASUREMENTS`] order.
    pub fn histograms(&self) -> &[Histogram<u64>] {
        &self.hist
    }
}

/// The first interval log that could not be written (a full disk, a removed directory):
/// the intervals after it are missing from every log, the histograms and summary are not.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {what}", path.display())]
pub struct LogWriteError {
    /// The log file.
    pub path: PathBuf,
    /// What failed.
    pub what: String,
}

/// The `DIR/latency/<measurement>.hlog` files: the standard HdrHistogram interval log (V2
/// deflate, base64), one interval per simulated second, untagged, so HdrHistogram's own
/// tools (the Java `HistogramLogProcessor`, Python `hdrh`) read them.
struct IntervalLogs {
    files: Vec<Option<std::io::BufWriter<std::fs::File>>>,
    paths: Vec<PathBuf>,
    interval: Vec<Histogram<u64>>,
    current: Vec<u64>,
    dt_s: f64,
    serializer: V2DeflateSerializer,
    error: Option<LogWriteError>,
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
            interval: MEASUREMENTS.iter().map(|_| histogram()).collect(),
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
            self.error = Some(LogWriteError {
                path: self.paths[i].clone(),
                what: e,
            });
        }
        self.interval[i].reset();
    }

    fn finish(&mut self) -> Result<Vec<PathBuf>, LogWriteError> {
        for i in 0..MEASUREMENTS.len() {
            self.write(i);
        }
        for (w, path) in self.files.iter_mut().zip(&self.paths) {
            if let Some(w) = w
                && let Err(e) = std::io::Write::flush(w)
            {
                self.error.get_or_insert(LogWriteError {
                    path: path.clone(),
                    what: e.to_string(),
                });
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

/// The latency table `hil run` prints: a row a measurement, in microseconds. With the
/// controller on another host, a last column says where each was measured.
pub fn table(summary: &BTreeMap<String, Percentiles>) -> String {
    use std::fmt::Write as _;
    let remote = summary.contains_key("link_rtt");
    let mut o = String::new();
    let _ = write!(
        o,
        "{:<24} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "latency [us]", "p50", "p90", "p99", "p99.9", "p99.99", "max", "count"
    );
    let _ = writeln!(o, "{}", if remote { "  where" } else { "" });
    let us = |v: u64| format!("{:.1}", v as f64 / 1e3);
    for (name, _) in MEASUREMENTS {
        if let Some(p) = summary.get(name) {
            let _ = write!(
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
            let where_ = if remote {
                format!("  {}", host_of(name))
            } else {
                String::new()
            };
            let _ = writeln!(o, "{where_}");
        }
    }
    o
}

/// One interval of a `DIR/latency/<measurement>.hlog` file, read back.
#[derive(Debug, Clone)]
pub struct LoggedInterval {
    /// Start of the interval, seconds from the run's start.
    pub start_s: f64,
    /// Length of the interval [s].
    pub duration_s: f64,
    /// Every value recorded in the interval [ns].
    pub histogram: Histogram<u64>,
}

/// Why an interval log could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadLogError {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The log.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A line is not an interval log line (a truncated or foreign file).
    #[error("{path}: line {line}: {what}")]
    Format {
        /// The log.
        path: PathBuf,
        /// 1-based line of the first bad entry (counted from the file's start).
        line: usize,
        /// What is wrong with it.
        what: String,
    },
}

/// Read a whole interval log (as [`Latency::new`] writes it, or any untagged HdrHistogram
/// V2 log): every interval, in file order.
pub fn read_log(path: &Path) -> Result<Vec<LoggedInterval>, ReadLogError> {
    use base64::Engine as _;
    use hdrhistogram::serialization::Deserializer;
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
    let bytes = std::fs::read(path).map_err(|source| ReadLogError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let format = |line: usize, what: String| ReadLogError::Format {
        path: path.to_path_buf(),
        line,
        what,
    };
    // The iterator skips comments; count lines ourselves to name the bad one.
    let header_lines = bytes
        .split(|b| *b == b'\n')
        .take_while(|l| l.starts_with(b"#") || l.starts_with(b"\"StartTimestamp\""))
        .count();
    let mut deserializer = Deserializer::new();
    let mut out = Vec::new();
    for entry in IntervalLogIterator::new(&bytes) {
        let line = header_lines + out.len() + 1;
        let entry = entry.map_err(|e| format(line, format!("not an interval log line ({e:?})")))?;
        let LogEntry::Interval(i) = entry else {
            continue;
        };
        let raw = base64::engine::general_purpose::STANDARD
            .decode(i.encoded_histogram())
            .map_err(|e| format(line, format!("histogram is not base64 ({e})")))?;
        let histogram: Histogram<u64> = deserializer
            .deserialize(&mut raw.as_slice())
            .map_err(|e| format(line, format!("histogram does not decode ({e:?})")))?;
        out.push(LoggedInterval {
            start_s: i.start_timestamp().as_secs_f64(),
            duration_s: i.duration().as_secs_f64(),
            histogram,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #[test]
    fn microsecond_counts_fold_nanoseconds_and_keep_every_sample() {
        let mut h = super::histogram();
        for v in [1_200u64, 1_900, 2_100, 2_100, 150_000, 3_000_000] {
            h.record(v).unwrap();
        }
        let c = super::microsecond_counts(&h);
        assert_eq!(&c[..3], &[[1, 2], [2, 2], [150, 1]]);
        assert_eq!(c.iter().map(|b| b[1]).sum::<u64>(), 6);
        assert!(c[3][0] >= 3000 && c[3][0] < 3010, "{c:?}");
    }

    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("latency-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    /// What a run writes, `hil plot` reads back: the same intervals and counts.
    #[test]
    fn interval_logs_read_back_as_written() {
        let dir = scratch("roundtrip");
        let mut l = Latency::new(Some((&dir, 0.001))).unwrap();
        // 2.5 s at 1 kHz: intervals 0, 1 and the half second 2.
        for k in 0..2500u64 {
            l.record(id::TURNAROUND, 1000 + k, k);
        }
        let files = l.finish_logs().unwrap();
        assert_eq!(files.len(), 1);
        let got = read_log(&files[0]).unwrap();
        let starts: Vec<f64> = got.iter().map(|i| i.start_s).collect();
        let counts: Vec<u64> = got.iter().map(|i| i.histogram.len()).collect();
        assert_eq!(starts, [0.0, 1.0, 2.0]);
        assert_eq!(counts, [1000, 1000, 500]);
        assert_eq!(got[1].histogram.min(), 2000);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A log cut mid-line is refused with the file and the line, not half read.
    #[test]
    fn a_truncated_log_names_its_line() {
        let dir = scratch("truncated");
        let mut l = Latency::new(Some((&dir, 0.001))).unwrap();
        for k in 0..2000u64 {
            l.record(id::TURNAROUND, 1000 + k, k);
        }
        let path = l.finish_logs().unwrap().remove(0);
        let text = std::fs::read_to_string(&path).unwrap();
        let lines = text.lines().count();
        std::fs::write(&path, &text[..text.len() - 40]).unwrap();
        let e = read_log(&path).unwrap_err().to_string();
        assert!(e.contains("turnaround.hlog"), "{e}");
        assert!(e.contains(&format!("line {lines}")), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
