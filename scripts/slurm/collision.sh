#!/usr/bin/env bash
# Submits a study's missing collision models to Slurm: an array with one
# task per layout that generates the layout's pair data into DATA and fits
# MODELS/cm-<layout>.json from them (collision-task.sbatch; docs/collision.md).
# A layout whose model exists is left as it is. Prints the array's job id
# on stdout, so that a sweep can wait for it.
#
# Usage: scripts/slurm/collision.sh SCENARIO MODELS [GENERATE FLAGS...]
#   e.g. scripts/slurm/collision.sh scenarios/paper.toml models --repetitions 200000
# GENERATE FLAGS go to every `bunkerlab collision generate`.
# Environment:
#   BUNKERLAB  the binary (default: bunkerlab on PATH)
#   LAYOUTS    the layouts (default: the scenario's)
#   DATA       where the pair data go (default: data)
#   CPUS       CPUs per task (default 2)
#   AFTER      job ids (a:b:c) whose success the tasks wait for
# sbatch reads its own SBATCH_* variables too (SBATCH_PARTITION,
# SBATCH_TIMELIMIT, SBATCH_ACCOUNT, ...).
set -euo pipefail
if [ $# -lt 2 ]; then
  sed -n '2,/^set -euo/p' "$0" | sed '$d' >&2
  exit 2
fi
scenario=$1 models=$2
shift 2
bunkerlab=${BUNKERLAB:-bunkerlab}
here=$(cd "$(dirname "$0")" && pwd)
data=${DATA:-data}
# `validate` lists the scenario's layouts, however its file writes them.
layouts=${LAYOUTS:-$("$bunkerlab" validate "$scenario" | sed -n 's/^  layout *\([^:]*\):.*/\1/p' | tr '\n' ' ')}
read -r -a layout_list <<<"$layouts"
mkdir -p "$data/logs"
after=()
if [ -n "${AFTER:-}" ]; then
  # A failed job among them cancels these instead of leaving them pending.
  after=(--dependency="afterok:$AFTER" --kill-on-invalid-dep=yes)
fi
array=$(sbatch --parsable --array="0-$((${#layout_list[@]} - 1))" --cpus-per-task="${CPUS:-2}" \
  --output="$data/logs/%x-%A_%a.out" "${after[@]}" \
  "$here/collision-task.sbatch" "$scenario" "$models" "$data" "$layouts" "$@")
array=${array%%;*}
echo "$models: ${#layout_list[@]} collision models in job $array" >&2
echo "$array"
