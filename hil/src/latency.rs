//! Latency, jitter and compute time of a run, from the timing fields the processes put in
//! their samples: every sample is recorded (no sampling) into an HdrHistogram at 1 ns
//! resolution over 1 ns .. 10 s with 3 significant digits.

use hdrhistogram::Histogram;
use ipc::{Command, Measurement, PlantState, Surfaces, flags};
use serde::Serialize;
use std::collections::BTreeMap;

/// Highest trackable value [ns]: 10 s.
pub const MAX_NS: u64 = 10_000_000_000;

/// The measurements, in report order: `(name, what)`.
pub const MEASUREMENTS: [(&str, &str); 10] = [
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
];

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

/// One histogram per measurement.
pub struct Latency {
    hist: Vec<Histogram<u64>>,
    realtime: bool,
}

fn new_hist() -> Histogram<u64> {
    Histogram::new_with_bounds(1, MAX_NS, 3).expect("valid histogram bounds")
}

impl Latency {
    /// Empty histograms; the wake-up lateness only counts in real-time mode.
    pub fn new(realtime: bool) -> Self {
        Self {
            hist: MEASUREMENTS.iter().map(|_| new_hist()).collect(),
            realtime,
        }
    }

    fn rec(&mut self, i: usize, v: u64) {
        // Values above 10 s are clamped to it (and still counted); 0 is recorded as 1 ns.
        self.hist[i].saturating_record(v.max(1));
    }

    /// A plant state: carries frame k-1's hop, turnaround and compute, and frame k's
    /// wake-up lateness. The first state has no previous frame.
    pub fn plant(&mut self, s: &PlantState) {
        let k = s.header.frame;
        if k > 0 {
            if s.flags & flags::PREV_MISSED == 0 {
                self.rec(3, s.hop_in_prev_ns);
                self.rec(4, s.turnaround_prev_ns);
            }
            self.rec(5, s.compute_prev_ns);
        }
        if self.realtime && s.flags & flags::FINAL == 0 {
            self.rec(9, s.wake_late_ns);
        }
    }

    /// A measurement (not the FINAL marker).
    pub fn sensor(&mut self, m: &Measurement) {
        self.rec(0, m.hop_in_ns);
        self.rec(6, m.compute_ns);
    }

    /// A command (not the FINAL marker).
    pub fn controller(&mut self, c: &Command) {
        self.rec(1, c.hop_in_ns);
        if c.flags & flags::FRESH != 0 {
            self.rec(7, c.compute_ns);
        }
    }

    /// Surface positions (not the FINAL marker).
    pub fn actuator(&mut self, s: &Surfaces) {
        self.rec(2, s.hop_in_ns);
        self.rec(8, s.compute_ns);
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
