#!/usr/bin/env bash
#SBATCH --job-name=bunkerlab-merge
# The last job of a sharded sweep (scripts/slurm/sweep.sh submits it after
# the array): merges OUT/shards/* into OUT/results.sqlite (a store already
# there is merged too) and writes the report in OUT. `report` refuses a
# store that lacks a shard, so the job fails then, naming what is missing.
# Usage: sbatch --dependency=afterok:ARRAY sweep-merge.sbatch OUT
set -euo pipefail
out=$1
bunkerlab=${BUNKERLAB:-bunkerlab}
"$bunkerlab" merge "$out" "$out"/shards/shard-*
"$bunkerlab" report "$out"
