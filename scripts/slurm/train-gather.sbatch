#!/usr/bin/env bash
#SBATCH --job-name=bunkerlab-gather
# The last job of a training array (scripts/slurm/train.sh submits it):
# copies every task's seeds from WORK/task-*/ into MODELS, then checks that
# seeds 0..SEEDS-1 of every layout and agent are there and are the models
# the scenario asks for, and tabulates them (`bunkerlab models`).
# Usage: sbatch --dependency=afterok:ARRAY train-gather.sbatch SCENARIO MODELS WORK SEEDS "LAYOUTS" "AGENTS" [TRAIN FLAGS...]
set -euo pipefail
scenario=$1 models=$2 work=$3 seeds=$4
read -r -a layouts <<<"$5"
read -r -a agents <<<"$6"
shift 6
bunkerlab=${BUNKERLAB:-bunkerlab}

# Copies $1 to $2 through a temporary name, so that an interrupted copy
# never leaves a file that looks whole; a file already at $2 must be the
# same bytes: a seed is never overwritten by another.
install_file() {
  if [ -e "$2" ]; then
    cmp -s "$1" "$2" || {
      echo "error: $2 exists and differs from $1; remove one of them" >&2
      return 1
    }
    return 0
  fi
  mkdir -p "$(dirname "$2")"
  cp "$1" "$2.partial"
  mv "$2.partial" "$2"
}

for task_dir in "$work"/task-*; do
  [ -d "$task_dir" ] || continue
  # The JSONs last: a seed counts as finished once its JSON exists.
  while IFS= read -r file; do
    file=${file#./}
    install_file "$task_dir/$file" "$models/$file"
  done < <(cd "$task_dir" && find . -type f ! -name '*.json' && find . -type f -name '*.json')
done

status=0
for layout in "${layouts[@]}"; do
  for agent in "${agents[@]}"; do
    dir=$models/$layout/$agent
    for ((seed = 0; seed < seeds; seed++)); do
      if [ ! -e "$dir/seed$seed.json" ]; then
        echo "error: $dir has no seed $seed" >&2
        status=1
      fi
    done
    if [ "$status" = 0 ]; then
      # Every seed is there, so `train` trains none: it checks each one (its
      # weights against the digest in its JSON, the facility it records
      # against the scenario's, its settings and schedule) and refuses,
      # naming it, any that is not the model asked for.
      "$bunkerlab" train --scenario "$scenario" --layout "$layout" --agent "$agent" --seeds "0..$seeds" --out "$dir" "$@"
    fi
  done
done
[ "$status" = 0 ] || exit 1
"$bunkerlab" models --scenario "$scenario" --models "$models"
