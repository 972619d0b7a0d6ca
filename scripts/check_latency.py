#!/usr/bin/env python3
"""Decode a run's HdrHistogram interval logs with an independent implementation (the
Python `hdrhistogram` package) and check them against the run's summary.json.

usage: check_latency.py RUN_DIR

For every measurement in summary.json's latency_ns: its latency/<name>.hlog exists, holds
one interval per simulated second at most, and the intervals added together have exactly
the summary's count and max, and the same p50, p90, p99 and p99.9. A quantile q is the
value of rank ceil(q n) among the n recorded values (the convention of the Rust
hdrhistogram crate; the Python package rounds the rank instead, which differs by one rank
on some counts), compared to HdrHistogram's 3 significant digits. Prints one JSON line;
exits 1 on the first failure.
"""
import json
import os
import sys

from hdrh.histogram import HdrHistogram
from hdrh.log import HistogramLogReader


def fail(msg):
    print(json.dumps({"ok": False, "error": msg}))
    sys.exit(1)


def close(a, b):
    # Same bucket: equal to three significant digits.
    return a == b or abs(a - b) <= max(a, b) * 1e-3


def main():
    run_dir = sys.argv[1]
    with open(os.path.join(run_dir, "summary.json")) as f:
        summary = json.load(f)
    lat = summary.get("latency_ns") or fail("summary.json has no latency_ns")
    checked = {}
    for name, want in lat.items():
        path = os.path.join(run_dir, "latency", f"{name}.hlog")
        if not os.path.isfile(path):
            fail(f"{path} missing for measurement {name}")
        reader = HistogramLogReader(path, HdrHistogram(1, 10_000_000_000, 3))
        total = HdrHistogram(1, 10_000_000_000, 3)
        intervals = 0
        while True:
            h = reader.get_next_interval_histogram()
            if h is None:
                break
            intervals += 1
            total.add(h)
        if intervals == 0:
            fail(f"{path}: no intervals")
        frames = summary["frames"]
        seconds = frames * 0.001 * 1.0001 + 1
        if intervals > seconds + 1:
            fail(f"{path}: {intervals} intervals for {frames} frames")
        values = []
        for item in total.get_recorded_iterator():
            values.extend([item.value_iterated_to] * item.count_added_in_this_iter_step)
        n = len(values)

        def at(permille):
            rank = max(1, -(-permille * n // 1000))  # ceil(permille * n / 1000), exact
            return values[rank - 1]

        got = {
            "count": total.get_total_count(),
            "p50": at(500),
            "p90": at(900),
            "p99": at(990),
            "p999": at(999),
            "max": total.get_max_value(),
        }
        if got["count"] != want["count"]:
            fail(f"{name}: log count {got['count']}, summary {want['count']}")
        for k in ("p50", "p90", "p99", "p999", "max"):
            if not close(got[k], want[k]):
                fail(f"{name} {k}: log {got[k]}, summary {want[k]}")
        checked[name] = {"intervals": intervals, "count": got["count"]}
    print(json.dumps({"ok": True, "measurements": checked}))


if __name__ == "__main__":
    main()
