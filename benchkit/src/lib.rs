//! A dependency-free micro-benchmark loop. It has no dependencies on purpose: a benchmark
//! crate with its own dependency tree (criterion, divan) would change the features of
//! shared dependencies under `cargo test` and make cargo build the whole tree twice.
//!
//! Each benchmark runs in samples of a calibrated number of iterations (each sample about
//! 1 ms); the report is the median and the 10th/90th percentile of the per-iteration time
//! over the samples, which is robust on a shared, noisy machine.
#![warn(missing_docs)]

use std::hint::black_box;
use std::time::{Duration, Instant};

/// Per-iteration time of one benchmark [ns].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Median over the samples.
    pub median_ns: f64,
    /// 10th percentile.
    pub p10_ns: f64,
    /// 90th percentile.
    pub p90_ns: f64,
    /// Samples taken.
    pub samples: usize,
    /// Iterations per sample.
    pub iters: u64,
}

/// Time `f` (its result is kept alive with `black_box`).
pub fn time<T>(samples: usize, mut f: impl FnMut() -> T) -> Timing {
    // Calibrate: iterations that take about 1 ms.
    let mut iters = 1u64;
    loop {
        let t = Instant::now();
        for _ in 0..iters {
            black_box(f());
        }
        if t.elapsed() >= Duration::from_millis(1) || iters >= 1 << 30 {
            break;
        }
        iters *= 2;
    }
    let per: Vec<f64> = (0..samples.max(1))
        .map(|_| {
            let t = Instant::now();
            for _ in 0..iters {
                black_box(f());
            }
            t.elapsed().as_nanos() as f64 / iters as f64
        })
        .collect();
    Timing::of(per, iters)
}

impl Timing {
    /// The summary of per-iteration times `per` [ns], each over `iters` iterations.
    fn of(mut per: Vec<f64>, iters: u64) -> Self {
        Self {
            median_ns: quantile(&mut per, 0.5),
            p10_ns: quantile(&mut per, 0.1),
            p90_ns: quantile(&mut per, 0.9),
            samples: per.len(),
            iters,
        }
    }
}

/// Time single calls of `f`, each after an untimed `before()`: for costs that depend on
/// what ran before (a sleep, other work through the caches), which [`time`]'s back-to-back
/// iterations hide.
pub fn time_each<T>(samples: usize, mut before: impl FnMut(), mut f: impl FnMut() -> T) -> Timing {
    let per: Vec<f64> = (0..samples.max(1))
        .map(|_| {
            before();
            let t = Instant::now();
            black_box(f());
            t.elapsed().as_nanos() as f64
        })
        .collect();
    Timing::of(per, 1)
}

/// The `q` quantile of `v` (nearest rank; sorts `v`); NaN when empty.
pub fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize]
}

/// The median of `v` (sorts `v`); NaN when empty.
pub fn median(v: &mut [f64]) -> f64 {
    quantile(v, 0.5)
}

/// Print a table header for [`row`].
pub fn header(title: &str, baseline: &str) {
    println!("{title}");
    println!(
        "{:<32} {:>12} {:>12} {:>12} {:>10}",
        "",
        "median",
        "p10",
        "p90",
        format!("x {baseline}")
    );
}

/// Print one benchmark as a row, with its ratio to `baseline`'s median.
pub fn row(name: &str, t: &Timing, baseline: &Timing) {
    let f = |ns: f64| {
        if ns >= 1000.0 {
            format!("{:.2} us", ns / 1000.0)
        } else {
            format!("{ns:.1} ns")
        }
    };
    println!(
        "{name:<32} {:>12} {:>12} {:>12} {:>10.2}",
        f(t.median_ns),
        f(t.p10_ns),
        f(t.p90_ns),
        t.median_ns / baseline.median_ns
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slower_function_measures_slower() {
        let fast = time(5, || black_box(1u64) + 1);
        let slow = time(5, || (0..2000u64).map(black_box).sum::<u64>());
        assert!(
            slow.median_ns > 10.0 * fast.median_ns,
            "{slow:?} vs {fast:?}"
        );
        assert!(fast.p10_ns <= fast.median_ns && fast.median_ns <= fast.p90_ns);
    }
}
