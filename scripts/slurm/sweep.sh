#!/usr/bin/env bash
# Submits a sharded sweep to Slurm: an array whose task K runs shard K/N
# into OUT/shards/shard-K (sweep-shard.sbatch), then one job, once every
# task has succeeded, that merges the shards into OUT, grows the studied
# range there and writes the report (sweep-merge.sbatch). Prints the merge
# job's id on stdout, so that other jobs can wait for it.
#
# Usage: scripts/slurm/sweep.sh SCENARIO OUT SHARDS [SWEEP FLAGS...]
#   e.g. scripts/slurm/sweep.sh scenarios/paper.toml reports/paper-full 8 --variants all
# Environment:
#   BUNKERLAB  the binary (default: bunkerlab on PATH)
#   CPUS       CPUs per shard (default 2), given to the sweep as --jobs
#   TASKS      the shards to submit, as an sbatch --array list (default: all,
#              0-(SHARDS-1)); TASKS=3 reruns shard 3 and merges again
#   AFTER      job ids (a:b:c) whose success the shards wait for, e.g. the
#              jobs of train.sh and collision.sh
# sbatch reads its own SBATCH_* variables too (SBATCH_PARTITION,
# SBATCH_TIMELIMIT, SBATCH_ACCOUNT, ...).
set -euo pipefail
if [ $# -lt 3 ]; then
  sed -n '2,/^set -euo/p' "$0" | sed '$d' >&2
  exit 2
fi
scenario=$1 out=$2 shards=$3
shift 3
here=$(cd "$(dirname "$0")" && pwd)
# Slurm opens a job's log before the job runs: its folder must exist.
mkdir -p "$out/logs"
after=()
if [ -n "${AFTER:-}" ]; then
  # A failed job among them cancels these instead of leaving them pending.
  after=(--dependency="afterok:$AFTER" --kill-on-invalid-dep=yes)
fi
array=$(sbatch --parsable --array="${TASKS:-0-$((shards - 1))}" --cpus-per-task="${CPUS:-2}" \
  --output="$out/logs/%x-%A_%a.out" "${after[@]}" \
  "$here/sweep-shard.sbatch" "$scenario" "$out" "$shards" "$@")
array=${array%%;*}
# A failed or cancelled shard can never satisfy afterok: the merge is then
# cancelled instead of left pending.
merge=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes \
  --cpus-per-task="${CPUS:-2}" --output="$out/logs/%x-%j.out" \
  "$here/sweep-merge.sbatch" "$scenario" "$out" "$@")
merge=${merge%%;*}
echo "$out: shards in job $array, merge and report in job $merge once every shard succeeded" >&2
echo "$merge"
