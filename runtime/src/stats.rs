//! Running latency figures a process publishes once per simulated second on the stats topic,
//! for the launcher's status line and the recorder. Simulated, not wall, seconds: in real
//! time they are the same, and in lockstep (many simulated seconds per wall second) the
//! recording's latency plots then get one point per second of its `sim_time` timeline, like
//! the interval logs. Histograms are allocated at start-up;
//! recording into them allocates nothing, and the percentiles come from one pass over the
//! recorded buckets.

use hdrhistogram::Histogram;
use ipc::{ProcessStats, Pub, StatLine, Topic, clock};
use latency::histogram as hist;

struct Line {
    measurement: u32,
    interval: Histogram<u64>,
    total: Histogram<u64>,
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

/// p50, p99, p99.9 of a histogram in one pass.
fn quantiles(h: &Histogram<u64>) -> (u64, u64, u64) {
    let n = h.len();
    if n == 0 {
        return (0, 0, 0);
    }
    let targets = [0.5, 0.99, 0.999].map(|q: f64| ((q * n as f64).ceil() as u64).max(1));
    let mut out = [0u64; 3];
    let mut seen = 0u64;
    let mut next = 0;
    for v in h.iter_recorded() {
        seen += v.count_at_value();
        while next < 3 && seen >= targets[next] {
            out[next] = h.highest_equivalent(v.value_iterated_to());
            next += 1;
        }
        if next == 3 {
            break;
        }
    }
    (out[0], out[1], out[2])
}

impl LiveStats {
    /// Stats of process number `process` (0 plant .. 3 actuator) for the given measurement
    /// ids (`latency::id`).
    pub fn new(
        endpoint: &ipc::Endpoint,
        process: u32,
        measurements: &[u32],
    ) -> Result<Self, ipc::IpcError> {
        Ok(Self {
            process,
            lines: measurements
                .iter()
                .take(4)
                .map(|m| Line {
                    measurement: *m,
                    interval: hist(),
                    total: hist(),
                })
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

    /// Record a value of line `i` [ns]. Into the interval's histogram only: the run's total
    /// takes the interval at each tick, so a frame touches one 200 KB histogram per line,
    /// not two (on a core shared by the chain, each was a cache miss).
    #[inline]
    pub fn record(&mut self, i: usize, ns: u64) {
        if let Some(l) = self.lines.get_mut(i) {
            l.interval.saturating_record(ns.max(1));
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
            // Same bounds on both sides, so this cannot fail; were it to, the total would
            // only lack this interval.
            let _ = l.total.add(&l.interval);
            let (p50, p99, p999) = quantiles(&l.interval);
            let (_, total_p99, _) = quantiles(&l.total);
            *slot = StatLine {
                measurement: l.measurement,
                reserved: 0,
                count: l.interval.len(),
                p50,
                p99,
                p999,
                max: l.interval.max(),
                total_count: l.total.len(),
                total_p99,
                total_max: l.total.max(),
            };
            l.interval.reset();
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
}
