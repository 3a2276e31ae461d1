#!/usr/bin/env bash
# Trains every committed policy of a scenario: its layouts x {naive-ppo,
# ppo-cl} x 15 seeds with its budget (scenarios/paper.toml: 6 layouts;
# scenarios/two-presses.toml: 7). Resumable: finished seeds are skipped.
# Usage: scripts/train-all.sh [SCENARIO] [BUNKERLAB_BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-scenarios/paper.toml}
bin=${2:-target/release/bunkerlab}
# The scenario's one-line `layouts = ["7b1p", ...]`.
layouts=$(sed -n 's/^layouts = \[\(.*\)\]/\1/p' "$scenario" | tr -d '"' | tr ',' ' ')
# PPO-CL first on every layout: it is the agent the report rests on.
for agent in ppo-cl naive-ppo; do
  for layout in $layouts; do
    "$bin" train --scenario "$scenario" --layout "$layout" --agent "$agent" --seeds 0..15
  done
done
