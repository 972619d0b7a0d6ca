#!/usr/bin/env bash
# A campaign on a real Slurm: starts a one-node cluster on this machine
# (scripts/slurm/local-cluster.sh), submits a small campaign as a job array of 4 shards
# with scripts/slurm/sweep.sbatch, waits, merges, and checks the merged runs.csv equals a
# local `hil sweep` of the same campaign byte for byte; then stops the daemons it started.
# Root only. Exit 0 when equal. Uses the release build (CARGO_TARGET_DIR or target/).
set -euo pipefail
cd "$(dirname "$0")/.."
here=$(pwd)
hil="${CARGO_TARGET_DIR:-$here/target}/release/hil"
[ -x "$hil" ] || { echo "build first: cargo build --release (no $hil)" >&2; exit 2; }
t0=$(date +%s)
work=$(mktemp -d /tmp/hil-slurm-XXXXXX)
chmod 755 "$work"
cleanup() {
  scancel --name=hil-sweep >/dev/null 2>&1 || true
  "$here/scripts/slurm/local-cluster.sh" stop || true
  rm -rf "$work"
}
trap cleanup EXIT
"$here/scripts/slurm/local-cluster.sh" start

# 4 x 2 grid, 3 draws, 2 seeds: 48 runs of 4 s.
cat > "$work/campaign.toml" <<'TOML'
name = "slurm_check"
base = "case1"
seed = 11
seeds = 2
draws = 3
metrics = ["alpha.rms_post_deg", "phi.rms_post_deg", "diverged"]
pass = "alpha.rms_post_deg <= 0.05 and not diverged"
[set]
duration_s = 4.0
[[grid]]
path = "damage[0].elevator"
values = [0.2, 0.4, 0.6, 0.8]
[[grid]]
path = "controller.nn"
values = ["on", "off"]
[[random]]
path = "damage[0].at_s"
uniform = [2.0, 3.5]
TOML

cd "$work"
job=$(HIL="$hil" sbatch --parsable --array=0-3 --output="$work/slurm-%A_%a.out" \
  "$here/scripts/slurm/sweep.sbatch" "$work/campaign.toml" "$work/out")
echo "submitted job array $job (4 shards)"
# Poll squeue rather than sbatch --wait (it backs off to ~10 s); at most 5 minutes.
for _ in $(seq 1 600); do
  [ -z "$(squeue -h -j "$job" 2>/dev/null)" ] && break
  sleep 0.5
done
[ -z "$(squeue -h -j "$job" 2>/dev/null)" ] || { echo "the array did not finish in 5 minutes" >&2; exit 1; }
for i in 0 1 2 3; do
  state=$(scontrol -o show job "${job}_$i" 2>/dev/null | sed -n 's/.*JobState=\([A-Z]*\).*/\1/p')
  if [ "$state" != COMPLETED ]; then
    echo "task $i: ${state:-unknown}" >&2
    cat "$work"/slurm-*_"$i".out >&2 || true
    exit 1
  fi
done
"$hil" sweep merge --out "$work/merged" "$work"/out/shard-*-of-4 >/dev/null
"$hil" sweep "$work/campaign.toml" --out "$work/local" --jobs 2 >/dev/null 2>&1
if cmp "$work/merged/runs.csv" "$work/local/runs.csv"; then
  echo "slurm: merged runs.csv ($(($(wc -l < "$work/merged/runs.csv") - 1)) rows) equals the local sweep; $(( $(date +%s) - t0 )) s in all"
else
  diff "$work/merged/runs.csv" "$work/local/runs.csv" | head >&2
  exit 1
fi
