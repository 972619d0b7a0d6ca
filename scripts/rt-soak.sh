#!/usr/bin/env bash
# The long version of `hil bench realtime`: for each load, cyclictest, the bare iceoryx2
# ring and the chain (case1 in real time, its last commands held after 15 s), each for
# DURATION_S, in SLICES turns (cyclictest, ring, chain, cyclictest, ...) so that the three
# share the host's spells. The defaults, 600 s per row in ten turns of 60 s, idle and
# under the CPU load, take an hour.
# Output as the bench's: OUT_DIR/bench.json (rows with their 1 us histograms),
# OUT_DIR/figures (histograms idle beside loaded; `hil plot OUT_DIR` draws them again),
# and the chain's run directories (OUT_DIR/chain-<load>-<slice>: summary.json,
# latency/*.hlog).
# Usage: scripts/rt-soak.sh [DURATION_S] [OUT_DIR] [LOADS] [SLICES]   (600, out/soak, none,cpu, 10)
set -euo pipefail
DURATION=${1:-600}
OUT=${2:-out/soak}
LOADS=${3:-none,cpu}
SLICES=${4:-10}
HIL=${HIL:-target/release/hil}
exec "$HIL" bench realtime --seconds "$DURATION" --slices "$SLICES" --load "$LOADS" --out "$OUT"
