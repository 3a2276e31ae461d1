#!/usr/bin/env bash
#SBATCH --job-name=bunkerlab-collision
# One task of a collision-model array (scripts/slurm/collision.sh submits
# it): task K makes the model of the K-th layout, unless it exists.
# Usage: sbatch --array=0-(LAYOUTS-1) collision-task.sbatch SCENARIO MODELS DATA "LAYOUTS" [GENERATE FLAGS...]
set -euo pipefail
scenario=$1 models=$2 data=$3
read -r -a layouts <<<"$4"
shift 4
bunkerlab=${BUNKERLAB:-bunkerlab}
task=${SLURM_ARRAY_TASK_ID:?run this as an array task (sbatch --array), or set SLURM_ARRAY_TASK_ID}
layout=${layouts[task]:?task $task is beyond the ${#layouts[@]} layouts}
model=$models/cm-$layout.json
if [ -e "$model" ]; then
  # A model made for another facility is refused by the sweep, which says so.
  echo "$model exists, left as it is" >&2
  exit 0
fi
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
"$bunkerlab" collision generate --scenario "$scenario" --layout "$layout" --out "$data/cm-$layout.bin" "$@"
"$bunkerlab" collision fit --scenario "$scenario" --data "$data/cm-$layout.bin" --out "$model"
