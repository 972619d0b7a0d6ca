#!/usr/bin/env bash
# One shard of a campaign per array task; merge the shards when the array is done.
#
#   sbatch --array=0-15 scripts/slurm/sweep.sbatch campaigns/monte_carlo_case1.toml out/mc
#   # when every task has finished:
#   hil sweep merge --out out/mc/merged out/mc/shard-*-of-16
#
# N (the shard count) is the array's size: `--array=0-(N-1)`. Each task runs shard
# SLURM_ARRAY_TASK_ID of N into OUT/shard-I-of-N with --resume, so a requeued or
# resubmitted task continues its own rows instead of starting over. OUT must be on a file
# system every node sees. `hil` is taken from PATH, or from $HIL.
#SBATCH --job-name=hil-sweep
#SBATCH --array=0-3
#SBATCH --cpus-per-task=1
#SBATCH --output=hil-sweep-%A_%a.out
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: sbatch --array=0-(N-1) $0 CAMPAIGN.toml OUT_DIR" >&2
  exit 2
fi
campaign=$1
out=$2
i=${SLURM_ARRAY_TASK_ID:?not in a Slurm job array (sbatch --array=0-N-1)}
n=${SLURM_ARRAY_TASK_COUNT:-$(( SLURM_ARRAY_TASK_MAX - SLURM_ARRAY_TASK_MIN + 1 ))}
hil=${HIL:-hil}
exec "$hil" sweep "$campaign" --shard "$i/$n" --out "$out/shard-$i-of-$n" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --resume
