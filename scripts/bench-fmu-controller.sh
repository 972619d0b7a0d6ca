#!/usr/bin/env bash
# A controller FMU's compute time against the built-in law's, back to back on this
# machine: N pairs of real-time case1 runs (1 kHz base rate, 100 Hz controller), the
# built-in Shin & Kim law, then examples/fmu/pd_controller.py built into an FMU by
# pythonfmu (a third-party exporter) and hosted in controller-proc. Prints
# compute_controller p50/p99 of each run, the p99 ratio of each pair and the median
# ratio. Needs the test venv (scripts/test.sh sets it up; HIL_VENV to use another).
#
#     scripts/bench-fmu-controller.sh [N=5] [DURATION_S=10]
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:-5}"
DUR="${2:-10}"
VENV="${HIL_VENV:-$HOME/.cache/hil-venv}"
PY="$VENV/bin/python"
cargo build --release --quiet
HIL=target/release/hil
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
"$PY" -m pythonfmu build -f examples/fmu/pd_controller.py --dest "$TMP" >/dev/null
LIBPY="$("$PY" -c "import os, sysconfig; print(os.path.join(sysconfig.get_config_var('LIBDIR'), sysconfig.get_config_var('LDLIBRARY')))")"
lat() { python3 -c "import json,sys; h=json.load(open(sys.argv[1]))['latency_ns']['compute_controller']; print(h['p50']/1e3, h['p99']/1e3)" "$1/summary.json"; }
printf '%-4s %22s %22s %8s\n' pair "built-in p50/p99 [us]" "FMU p50/p99 [us]" "p99 x"
ratios=()
for i in $(seq 1 "$N"); do
  "$HIL" run --scenario case1 --mode realtime --duration "$DUR" --no-record --max-misses 100000 \
    --out "$TMP/b$i" >/dev/null || true
  "$HIL" run --scenario case1 --mode realtime --duration "$DUR" --no-record --max-misses 100000 \
    --controller "fmu:$TMP/PdController.fmu" --fmu-preload "$LIBPY" --out "$TMP/f$i" >/dev/null || true
  read -r b50 b99 < <(lat "$TMP/b$i")
  read -r f50 f99 < <(lat "$TMP/f$i")
  r=$(python3 -c "print(f'{$f99/$b99:.2f}')")
  ratios+=("$r")
  printf '%-4s %10.1f / %-9.1f %10.1f / %-9.1f %8s\n' "$i" "$b50" "$b99" "$f50" "$f99" "$r"
done
python3 -c "import statistics,sys; r=[float(x) for x in sys.argv[1:]]; print(f'median compute_controller p99 ratio FMU / built-in: {statistics.median(r):.2f} (min {min(r):.2f}, max {max(r):.2f}, {len(r)} pairs)')" "${ratios[@]}"
