#!/usr/bin/env bash
# Long real-time soaks of case1: idle and with both cores saturated, each with the default
# real-time settings (SCHED_FIFO, all stages on core 0, mlockall) and plain (none of them).
# Usage: scripts/rt-soak.sh [DURATION_S] [OUT_DIR]   (default 600 s, out/soak)
# Prints one summary line per run; the full reports are in OUT_DIR/<name>/.
set -euo pipefail
DURATION=${1:-600}
OUT=${2:-out/soak}
HIL=${HIL:-target/release/hil}
mkdir -p "$OUT"
PLAIN="$OUT/case1-plain.toml"
cp scenarios/case1.toml "$PLAIN"
printf '\n[pipeline.realtime]\ncores = {}\nfifo_priority = {}\nlock_memory = false\n' >> "$PLAIN"

LOAD_PIDS=()
stop_load() { for p in "${LOAD_PIDS[@]}"; do kill "$p" 2>/dev/null || true; done; LOAD_PIDS=(); }
trap stop_load EXIT

run() { # name load(0|1) config-args...
  local name=$1 load=$2; shift 2
  if [ "$load" = 1 ]; then
    for _ in 1 2; do sh -c 'while :; do :; done' & LOAD_PIDS+=($!); done
  fi
  "$HIL" run "$@" --mode realtime --duration "$DURATION" --max-misses 100000000 \
    --no-record --out "$OUT/$name" > "$OUT/$name.out" 2>&1 || true
  stop_load
  python3 - "$OUT/$name/summary.json" "$name" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
t = s["latency_ns"]["turnaround"]; w = s["latency_ns"]["wake_late_plant"]
us = lambda v: f"{v / 1000:.1f}"
print(f"{sys.argv[2]:<16} {s['status']:<10} misses {s['deadline']['misses']:>7} "
      f"turnaround p50/p99/p99.99/max {us(t['p50'])}/{us(t['p99'])}/{us(t['p9999'])}/{us(t['max'])} us "
      f"wake-late max {us(w['max'])} us causes {s['deadline']['causes']}")
PY
}
run idle-default 0 --scenario case1
run idle-plain 0 --config "$PLAIN"
run loaded-default 1 --scenario case1
run loaded-plain 1 --config "$PLAIN"
