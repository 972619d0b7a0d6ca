#!/usr/bin/env bash
# The long version of `hil bench realtime`: for each load, cyclictest, the bare iceoryx2
# ring and the chain (case1 in real time, its last commands held after 15 s), each for
# DURATION_S. The defaults, 600 s per row idle and under the CPU load, take an hour.
# Output as the bench's: OUT_DIR/bench.json (rows with their 1 us histograms),
# OUT_DIR/figures (histograms idle beside loaded; `hil plot OUT_DIR` draws them again),
# and the chain's run directories (OUT_DIR/chain-<load>: summary.json, latency/*.hlog).
# Usage: scripts/rt-soak.sh [DURATION_S] [OUT_DIR] [LOADS]   (600, out/soak, none,cpu)
set -euo pipefail
DURATION=${1:-600}
OUT=${2:-out/soak}
LOADS=${3:-none,cpu}
HIL=${HIL:-target/release/hil}
exec "$HIL" bench realtime --seconds "$DURATION" --load "$LOADS" --out "$OUT"
