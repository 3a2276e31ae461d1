#!/usr/bin/env bash
#SBATCH --job-name=bunkerlab-train
# One task of a training array (scripts/slurm/train.sh submits it). The
# tasks enumerate layout × agent × seed range: task T trains the seeds of
# its range that MODELS/<layout>/<agent> lacks into WORK/task-T/<layout>/<agent>.
# A seed trained in any task is the seed trained anywhere else (each has
# its own named random stream).
# Usage: sbatch --array=... train-task.sbatch SCENARIO MODELS WORK SEEDS SEEDS_PER_TASK "LAYOUTS" "AGENTS" [TRAIN FLAGS...]
set -euo pipefail
scenario=$1 models=$2 work=$3 seeds=$4 per_task=$5
read -r -a layouts <<<"$6"
read -r -a agents <<<"$7"
shift 7
bunkerlab=${BUNKERLAB:-bunkerlab}
task=${SLURM_ARRAY_TASK_ID:?run this as an array task (sbatch --array), or set SLURM_ARRAY_TASK_ID}
chunks=$(((seeds + per_task - 1) / per_task))
combo=$((task / chunks))
if [ "$combo" -ge $((${#layouts[@]} * ${#agents[@]})) ]; then
  echo "error: task $task is beyond the ${#layouts[@]} layouts × ${#agents[@]} agents × $chunks seed ranges" >&2
  exit 2
fi
layout=${layouts[combo / ${#agents[@]}]}
agent=${agents[combo % ${#agents[@]}]}
first=$((task % chunks * per_task))
end=$((first + per_task < seeds ? first + per_task : seeds))
missing=
for ((seed = first; seed < end; seed++)); do
  # A seed is finished once its JSON exists (written last); the gather
  # step checks the ones that are there.
  if [ -e "$models/$layout/$agent/seed$seed.json" ]; then
    echo "$models/$layout/$agent: seed $seed exists, not trained again" >&2
  else
    missing+=${missing:+,}$seed
  fi
done
if [ -z "$missing" ]; then
  echo "$layout $agent seeds $first..$end: none missing" >&2
  exit 0
fi
# `train` runs its seeds in parallel on every core it sees; Slurm gave this task these.
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
"$bunkerlab" train --scenario "$scenario" --layout "$layout" --agent "$agent" --seeds "$missing" --out "$work/task-$task/$layout/$agent" "$@"
