//! Running latency figures a process publishes once per simulated second on the stats topic,
//! for the launcher's status line and the recorder. Simulated, not wall, seconds: in real
//! time they are the same, and in lockstep (many simulated seconds per wall second) the
//! recording's latency plots then get one point per second of its `sim_time` timeline, like
//! the interval logs. Buffers and histograms are allocated at start-up; recording
//! allocates nothing. A tick sorts the interval's raw values (about a thousand) instead of
//! scanning a 25 600-bucket histogram: that scan, the total's `add` and the `reset` cost
//! 128 µs per line (measured), up to half a millisecond per tick on the real-time path.

use hdrhistogram::Histogram;
use ipc::{ProcessStats, Pub, StatLine, Topic, clock};
use latency::histogram as hist;

/// One measurement's running figures: the current interval and the run's total.
pub struct Line {
    measurement: u32,
    /// The interval's values, raw, up to the capacity fixed at start-up (a simulated
    /// second of base frames, and some).
    recent: Vec<u64>,
    /// The interval's values past `recent`'s capacity (none at the configured rate; kept
    /// so that no value is lost whatever the caller does).
    interval: Histogram<u64>,
    total: Histogram<u64>,
}

impl Line {
    /// Figures of measurement `measurement`, buffering up to `capacity` raw values per
    /// interval (past it, values go to a histogram: slower ticks, nothing lost).
    pub fn new(measurement: u32, capacity: usize) -> Self {
        Self {
            measurement,
            recent: Vec::with_capacity(capacity),
            interval: hist(),
            total: hist(),
        }
    }

    /// Record one value [ns].
    #[inline]
    pub fn record(&mut self, ns: u64) {
        let v = ns.clamp(1, self.total.high());
        if self.recent.len() < self.recent.capacity() {
            self.recent.push(v);
        } else {
            self.interval.saturating_record(v);
        }
    }

    /// The interval's figures (the total takes the interval), and a fresh interval. The
    /// same numbers as a histogram of the interval gives (the value at each quantile's
    /// rank, reported as the highest value of its bucket), so both paths agree.
    pub fn close_interval(&mut self) -> StatLine {
        let (count, p50, p99, p999, max) = if self.interval.is_empty() {
            self.recent.sort_unstable();
            for &v in &self.recent {
                self.total.saturating_record(v);
            }
            let n = self.recent.len();
            let at = |q: f64| {
                let rank = ((q * n as f64).ceil() as usize).clamp(1, n.max(1));
                self.recent
                    .get(rank - 1)
                    .map_or(0, |v| self.total.highest_equivalent(*v))
            };
            let max = self
                .recent
                .last()
                .map_or(0, |v| self.total.highest_equivalent(*v));
            (n as u64, at(0.5), at(0.99), at(0.999), max)
        } else {
            for &v in &self.recent {
                self.interval.saturating_record(v);
            }
            // Same bounds on both sides, so this cannot fail; were it to, the total would
            // only lack this interval.
            let _ = self.total.add(&self.interval);
            let (p50, p99, p999) = quantiles(&self.interval);
            let line = (self.interval.len(), p50, p99, p999, self.interval.max());
            self.interval.reset();
            line
        };
        self.recent.clear();
        let total_p99 = if self.total.is_empty() {
            0
        } else {
            self.total.value_at_quantile(0.99)
        };
        StatLine {
            measurement: self.measurement,
            reserved: 0,
            count,
            p50,
            p99,
            p999,
            max,
            total_count: self.total.len(),
            total_p99,
            total_max: self.total.max(),
        }
    }
}

/// Up to four measurements of one process.
pub struct LiveStats {
    process: u32,
    lines: Vec<Line>,
    out: Pub<ProcessStats>,
    last_ns: u64,
    next_sim_s: f64,
    /// Frames handled so far.
    pub frames: u64,
    /// Deadline misses so far.
    pub misses: u64,
    /// Late samples discarded so far.
    pub late_discarded: u64,
    /// Samples rejected so far.
    pub rejected: u64,
}

/// Raw values a line keeps per tick: a simulated second of base frames (one value each at
/// most), with room for the frame a tick's floating-point time lands beside.
fn values_per_tick(base_rate_hz: f64) -> usize {
    if base_rate_hz.is_finite() && base_rate_hz > 0.0 {
        (base_rate_hz.ceil() as usize).saturating_add(2)
    } else {
        0
    }
}

/// p50, p99, p99.9 of a histogram in one pass (hdrhistogram's chunked scan of the
/// counts: a fifth of the time its iterator takes over 25 600 buckets).
fn quantiles(h: &Histogram<u64>) -> (u64, u64, u64) {
    if h.is_empty() {
        return (0, 0, 0);
    }
    let mut q = h.value_at_quantiles([0.5, 0.99, 0.999]);
    let mut next = || q.next().unwrap_or(0);
    (next(), next(), next())
}

impl LiveStats {
    /// Stats of process number `process` (0 plant .. 3 actuator) for the given measurement
    /// ids (`latency::id`), in a run of `base_rate_hz` frames per simulated second (the
    /// size of each line's buffer of raw values).
    pub fn new(
        endpoint: &ipc::Endpoint,
        process: u32,
        measurements: &[u32],
        base_rate_hz: f64,
    ) -> Result<Self, ipc::IpcError> {
        Ok(Self {
            process,
            lines: measurements
                .iter()
                .take(4)
                .map(|m| Line::new(*m, values_per_tick(base_rate_hz)))
                .collect(),
            out: endpoint.publisher(Topic::Stats)?,
            last_ns: clock::monotonic_ns(),
            next_sim_s: 1.0,
            frames: 0,
            misses: 0,
            late_discarded: 0,
            rejected: 0,
        })
    }

    /// Record a value of `measurement` (a `latency::id`, one given to [`Self::new`]; others
    /// are ignored) [ns]: into the interval's buffer only (the run's total takes the
    /// interval at each tick, so a frame touches no 200 KB histogram).
    #[inline]
    pub fn record(&mut self, measurement: u32, ns: u64) {
        if let Some(l) = self.lines.iter_mut().find(|l| l.measurement == measurement) {
            l.record(ns);
        }
    }

    /// Frame `k` (at `sim_time_s`) is done, with `rejected` samples rejected so far: count
    /// it and publish if a simulated second has passed.
    pub fn frame_done(
        &mut self,
        k: u64,
        sim_time_s: f64,
        rejected: u64,
    ) -> Result<(), ipc::IpcError> {
        self.frames = k + 1;
        self.rejected = rejected;
        self.tick(k, sim_time_s, false)
    }

    /// Publish if the simulation has reached the next whole second (or `force`).
    pub fn tick(&mut self, frame: u64, sim_time_s: f64, force: bool) -> Result<(), ipc::IpcError> {
        // Frame times are k * dt in floating point; the tolerance keeps 0.999999... on the
        // second it means.
        const TOL_S: f64 = 1e-9;
        if !force && sim_time_s + TOL_S < self.next_sim_s {
            return Ok(());
        }
        self.next_sim_s = (sim_time_s + TOL_S).floor() + 1.0;
        let now = clock::monotonic_ns();
        let mut s = ProcessStats {
            process: self.process,
            flags: if force { ipc::flags::FINAL } else { 0 },
            frames: self.frames,
            interval_ns: now - self.last_ns,
            misses: self.misses,
            late_discarded: self.late_discarded,
            rejected: self.rejected,
            lines: [StatLine {
                measurement: u32::MAX,
                ..StatLine::default()
            }; 4],
            ..ProcessStats::default()
        };
        for (slot, l) in s.lines.iter_mut().zip(self.lines.iter_mut()) {
            *slot = l.close_interval();
        }
        self.last_ns = now;
        self.out.send(s, frame, sim_time_s)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_pass_quantiles_match_hdrhistogram() {
        let mut h = hist();
        for v in 1..=100_000u64 {
            h.record(v * 37 % 1_000_003 + 1).unwrap();
        }
        let (a, b, c) = quantiles(&h);
        assert_eq!(a, h.value_at_quantile(0.5));
        assert_eq!(b, h.value_at_quantile(0.99));
        assert_eq!(c, h.value_at_quantile(0.999));
    }

    #[test]
    fn buffered_intervals_report_what_histograms_report() {
        // One line buffers every value, the other none (every value into its histogram,
        // the path taken past the buffer's capacity): the published figures must agree,
        // tick after tick, including a tick with a value past the histogram's range.
        let mut buffered = Line::new(0, 2000);
        let mut histogram = Line::new(0, 0);
        let mut x: u64 = 1;
        for tick in 0..6u64 {
            let n = [1000, 1, 7, 1000, 0, 999][tick as usize];
            for i in 0..n {
                x = x
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let v = match i % 97 {
                    0 => 20_000_000_000,
                    1 => 0,
                    _ => 15_000 + (x >> 40) % (50_000 * (tick + 1)),
                };
                buffered.record(v);
                histogram.record(v);
            }
            assert_eq!(
                buffered.close_interval(),
                histogram.close_interval(),
                "tick {tick}"
            );
        }
        assert!(
            buffered.recent.capacity() >= 2000,
            "the buffer was not reallocated"
        );
        assert_eq!(values_per_tick(1000.0), 1002);
        assert_eq!(values_per_tick(f64::NAN), 0);
    }
}
