#!/usr/bin/env bash
# cyclictest and `hil doctor`'s timer test back to back, same rate, priority and core,
# N pairs (default 3) of S seconds (default 5): one row per pair, and the doctor's p50
# over cyclictest's average (the target: within 1.5x + 10 us). Needs root and rt-tests.
set -euo pipefail
cd "$(dirname "$0")/.."
hil="${CARGO_TARGET_DIR:-target}/release/hil"
pairs=${1:-3}
secs=${2:-5}
core=0
prio=80
loops=$((secs * 1000))
printf "%-4s | %-34s | %-46s | %s\n" pair "cyclictest min/avg/max [us]" "hil doctor min/mean/p50/p99/max [us]" "p50 / avg"
for i in $(seq 1 "$pairs"); do
  c=$(cyclictest -q -m -t 1 -p "$prio" -a "$core" -i 1000 -l "$loops" | tail -1)
  cmin=$(sed -n 's/.*Min: *\([0-9]*\).*/\1/p' <<<"$c")
  cavg=$(sed -n 's/.*Avg: *\([0-9]*\).*/\1/p' <<<"$c")
  cmax=$(sed -n 's/.*Max: *\([0-9]*\).*/\1/p' <<<"$c")
  d=$("$hil" doctor --json --seconds "$secs" --rate-hz 1000 \
      --set "pipeline.realtime.cores.plant=$core" --set "pipeline.realtime.fifo_priority.plant=$prio" || true)
  read -r dmin dmean dp50 dp99 dmax < <(python3 -c 'import json,sys; t=json.load(sys.stdin)["timer"]; print(t["min_us"], t["mean_us"], t["p50_us"], t["p99_us"], t["max_us"])' <<<"$d")
  printf "%-4s | %-34s | %-46s | %.2f\n" "$i" "$cmin / $cavg / $cmax" "$dmin / $(printf %.1f "$dmean") / $dp50 / $dp99 / $dmax" "$(python3 -c "print($dp50/$cavg)")"
done
