#!/usr/bin/env bash
#SBATCH --job-name=bunkerlab-sweep
# One task of a sweep's array (scripts/slurm/sweep.sh submits it): task K
# runs shard K/SHARDS of the grid into OUT/shards/shard-K. A task that is
# rerun resumes its shard's store (finished cells are kept).
# Usage: sbatch --array=0-(SHARDS-1) sweep-shard.sbatch SCENARIO OUT SHARDS [SWEEP FLAGS...]
# Without Slurm, SLURM_ARRAY_TASK_ID=K bash sweep-shard.sbatch ... runs shard K.
set -euo pipefail
scenario=$1 out=$2 shards=$3
shift 3
bunkerlab=${BUNKERLAB:-bunkerlab}
task=${SLURM_ARRAY_TASK_ID:?run this as an array task (sbatch --array), or set SLURM_ARRAY_TASK_ID}
jobs=${SLURM_CPUS_PER_TASK:-1}
"$bunkerlab" sweep "$scenario" --shard "$task/$shards" --out "$out/shards/shard-$task" --jobs "$jobs" "$@"
