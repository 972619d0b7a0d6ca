#!/usr/bin/env bash
# The external controller's hop against the built-in one's, back to back on this machine:
# N pairs of 10 s real-time case1 runs, the built-in controller, then the Rust client's PD
# example placed where the built-in would run (`--place`: its core, SCHED_FIFO priority,
# mlockall). Prints hop_sensor_controller p50/p99 of each run, the p99 ratio of each pair,
# and the median ratio (issue 37's target: within 1.5x).
#
#     scripts/bench-client.sh [N=5] [DURATION_S=10]
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:-5}"
DUR="${2:-10}"
cargo build --release --quiet
cargo build --release --quiet -p hil-client --examples
HIL=target/release/hil
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
hop() { python3 -c "import json,sys; h=json.load(open(sys.argv[1]))['latency_ns']['hop_sensor_controller']; print(h['p50']/1e3, h['p99']/1e3)" "$1/summary.json"; }
printf '%-4s %22s %22s %8s\n' pair "built-in p50/p99 [us]" "external p50/p99 [us]" "p99 x"
ratios=()
for i in $(seq 1 "$N"); do
  "$HIL" run --scenario case1 --mode realtime --duration "$DUR" --no-record --max-misses 100000 \
    --out "$TMP/b$i" >/dev/null
  "$HIL" run --scenario case1 --mode realtime --duration "$DUR" --no-record --max-misses 100000 \
    --controller external --out "$TMP/e$i" >/dev/null &
  run=$!
  target/release/examples/pd_controller "$TMP/e$i" --place
  wait "$run"
  read -r b50 b99 < <(hop "$TMP/b$i")
  read -r e50 e99 < <(hop "$TMP/e$i")
  r=$(python3 -c "print(f'{$e99/$b99:.2f}')")
  ratios+=("$r")
  printf '%-4s %10.1f / %-9.1f %10.1f / %-9.1f %8s\n' "$i" "$b50" "$b99" "$e50" "$e99" "$r"
done
python3 -c "import statistics,sys; r=[float(x) for x in sys.argv[1:]]; print(f'median p99 ratio external / built-in: {statistics.median(r):.2f} (min {min(r):.2f}, max {max(r):.2f}, {len(r)} pairs)')" "${ratios[@]}"
