#!/usr/bin/env bash
#SBATCH --job-name=bunkerlab-merge
# The last job of a sharded sweep (scripts/slurm/sweep.sh submits it after
# the array): merges OUT/shards/* into OUT/results.sqlite (a store already
# there is merged too) and fails, naming what is missing, unless every
# shard is in; then resumes the merged store, which grows the studied range
# past the listed layouts (shards do not grow: docs/sweep.md, "Growing the
# range") and writes the report in OUT.
# Usage: sbatch --dependency=afterok:ARRAY sweep-merge.sbatch SCENARIO OUT [SWEEP FLAGS...]
set -euo pipefail
scenario=$1 out=$2
shift 2
bunkerlab=${BUNKERLAB:-bunkerlab}
jobs=${SLURM_CPUS_PER_TASK:-1}
"$bunkerlab" merge --every-shard "$out" "$out"/shards/shard-*
"$bunkerlab" sweep "$scenario" --out "$out" --jobs "$jobs" "$@"
