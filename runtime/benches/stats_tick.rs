//! One stats tick of one measurement line after a simulated second at 1 kHz (1000 values
//! of 15-75 µs), in the same run: the tick as it was (every value into a 25 600-bucket
//! histogram; the total takes it with `add`; percentiles from hdrhistogram's iterator;
//! `reset`), the histogram path as it is now (taken past the buffer's capacity), and the
//! raw-value buffer the processes use.

use hdrhistogram::Histogram;
use runtime::stats::Line;
use std::hint::black_box;

/// 1000 values, the same for every row.
fn values() -> Vec<u64> {
    let mut x: u64 = 1;
    (0..1000)
        .map(|_| {
            x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            15_000 + (x >> 40) % 60_000
        })
        .collect()
}

/// The tick before: p50, p99, p99.9 from one pass of the iterator, for both histograms.
fn iterator_quantiles(h: &Histogram<u64>) -> [u64; 3] {
    let n = h.len();
    let targets = [0.5, 0.99, 0.999].map(|q: f64| ((q * n as f64).ceil() as u64).max(1));
    let mut out = [0u64; 3];
    let (mut seen, mut next) = (0u64, 0);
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
    out
}

fn old_tick(interval: &mut Histogram<u64>, total: &mut Histogram<u64>, values: &[u64]) -> u64 {
    for &v in values {
        interval.saturating_record(v);
    }
    let _ = total.add(&*interval);
    let q = iterator_quantiles(interval);
    let t = iterator_quantiles(total);
    let m = interval.max() + total.max();
    interval.reset();
    q[1] + t[1] + m
}

fn tick(line: &mut Line, values: &[u64]) -> u64 {
    for &v in values {
        line.record(v);
    }
    line.close_interval().p99
}

fn main() {
    let v = values();
    let (mut interval, mut total) = (latency::histogram(), latency::histogram());
    let base = benchkit::time(200, || old_tick(&mut interval, &mut total, black_box(&v)));
    let mut histogram = Line::new(0, 0);
    let h = benchkit::time(200, || tick(&mut histogram, black_box(&v)));
    let mut buffered = Line::new(0, 1002);
    let t = benchkit::time(200, || tick(&mut buffered, black_box(&v)));
    benchkit::header("stats: 1000 values recorded, then one tick", "before");
    benchkit::row("before (histogram, iterator)", &base, &base);
    benchkit::row("histogram path (past buffer)", &h, &base);
    benchkit::row("raw-value buffer", &t, &base);
}
