#!/usr/bin/env bash
# Trains every committed policy: 6 layouts x {naive-ppo, ppo-cl} x 15 seeds
# with the default scenario's budget. Resumable: finished seeds are skipped.
# Usage: scripts/train-all.sh [BUNKERLAB_BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/bunkerlab}
# PPO-CL first on every layout: it is the agent the report rests on.
for agent in ppo-cl naive-ppo; do
  for layout in 7b1p 8b1p 9b1p 10b1p 11b1p 12b1p; do
    "$bin" train --scenario scenarios/paper.toml --layout "$layout" --agent "$agent" --seeds 0..15
  done
done
