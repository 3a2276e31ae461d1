#!/usr/bin/env bash
# Submits the training of a study's missing policy seeds to Slurm: an array
# whose every task trains the seeds of one layout, one learned agent and one
# seed range that MODELS lacks, into a folder of its own
# (train-task.sbatch), then one job, once every task has succeeded, that
# copies those folders into MODELS and checks every seed 0..SEEDS-1 there:
# its weights against their digest, its facility record against the
# scenario's, its training settings and schedule (train-gather.sbatch).
# Prints the gather job's id on stdout, so that a sweep can wait for it.
#
# Usage: scripts/slurm/train.sh SCENARIO MODELS SEEDS [SEEDS_PER_TASK [TRAIN FLAGS...]]
#   e.g. scripts/slurm/train.sh scenarios/paper.toml models 15 1
# MODELS is the study's models folder (models/ for the shipped roster,
# models/<scenario name>/ for any other; docs/models.md). TRAIN FLAGS go to
# every `bunkerlab train`, e.g. --budget 200000 for a quick study.
# Environment:
#   BUNKERLAB  the binary (default: bunkerlab on PATH)
#   LAYOUTS    the layouts to train (default: the scenario's)
#   AGENTS     the learned agents to train (default: "ppo-cl naive-ppo")
#   CPUS       CPUs per task (default: SEEDS_PER_TASK, at most 8)
#   WORK       the tasks' folders (default: MODELS-tasks)
#   AFTER      job ids (a:b:c) whose success the tasks wait for
# sbatch reads its own SBATCH_* variables too (SBATCH_PARTITION,
# SBATCH_TIMELIMIT, SBATCH_ACCOUNT, ...).
set -euo pipefail
if [ $# -lt 3 ]; then
  sed -n '2,/^set -euo/p' "$0" | sed '$d' >&2
  exit 2
fi
scenario=$1 models=$2 seeds=$3 per_task=${4:-1}
shift $(($# < 4 ? 3 : 4))
bunkerlab=${BUNKERLAB:-bunkerlab}
here=$(cd "$(dirname "$0")" && pwd)
work=${WORK:-${models%/}-tasks}
# `validate` lists the scenario's layouts, however its file writes them.
layouts=${LAYOUTS:-$("$bunkerlab" validate "$scenario" | sed -n 's/^  layout *\([^:]*\):.*/\1/p' | tr '\n' ' ')}
agents=${AGENTS:-ppo-cl naive-ppo}
read -r -a layout_list <<<"$layouts"
read -r -a agent_list <<<"$agents"
chunks=$(((seeds + per_task - 1) / per_task))
tasks=$((${#layout_list[@]} * ${#agent_list[@]} * chunks))
cpus=${CPUS:-$((per_task < 8 ? per_task : 8))}
mkdir -p "$work/logs"
after=()
if [ -n "${AFTER:-}" ]; then
  # A failed job among them cancels these instead of leaving them pending.
  after=(--dependency="afterok:$AFTER" --kill-on-invalid-dep=yes)
fi
array=$(sbatch --parsable --array="0-$((tasks - 1))" --cpus-per-task="$cpus" \
  --output="$work/logs/%x-%A_%a.out" "${after[@]}" \
  "$here/train-task.sbatch" "$scenario" "$models" "$work" "$seeds" "$per_task" "$layouts" "$agents" "$@")
array=${array%%;*}
gather=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes \
  --output="$work/logs/%x-%j.out" \
  "$here/train-gather.sbatch" "$scenario" "$models" "$work" "$seeds" "$layouts" "$agents" "$@")
gather=${gather%%;*}
echo "$models: $tasks training tasks in job $array, gathered and checked in job $gather once every task succeeded" >&2
echo "$gather"
