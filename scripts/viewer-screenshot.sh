#!/usr/bin/env bash
# Screenshot of the rerun viewer (the Python rerun-sdk's, same version as the recorder) on a
# recording, as the viewer opens it: the recording's own blueprint, no panel arranged by
# hand. Headless machines need Xvfb and a Vulkan software driver (Debian:
# apt-get install xvfb mesa-vulkan-drivers imagemagick).
# Usage: scripts/viewer-screenshot.sh RUN.rrd OUT.png [WIDTHxHEIGHT]
set -euo pipefail
RRD=$1
OUT=$2
SIZE=${3:-1800x1050}
RERUN=${RERUN:-$HOME/.cache/hil-venv/bin/rerun}
RAW=$(mktemp --suffix=.png)
trap 'rm -f "$RAW"' EXIT
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
# The viewer exits with a non-zero code after the screenshot; the file is what counts.
CMD=("$RERUN" "$RRD" --window-size "$SIZE" --screenshot-to "$RAW")
if [ -n "${DISPLAY:-}" ]; then "${CMD[@]}" >/dev/null 2>&1 || true
else xvfb-run -a -s "-screen 0 ${SIZE}x24" "${CMD[@]}" >/dev/null 2>&1 || true
fi
[ -s "$RAW" ] || { echo "error: the viewer wrote no screenshot (is a Vulkan driver installed?)" >&2; exit 1; }
# The viewer renders at scale 2; halve it and use a palette to keep the file small.
convert "$RAW" -resize 50% -strip "PNG8:$OUT"
echo "wrote $OUT"
