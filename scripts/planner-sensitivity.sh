#!/usr/bin/env bash
# Makes reports/planner-sensitivity/: does more planning keep helping? The
# planner on 12b1p at rollouts K x horizon H in {4, 16, 64} x {30, 60, 120},
# each a sweep of the paper study (its 10 tuning shifts, then evaluation
# shifts up to 300: the same shifts for every K, H), compared against the
# default K = 16, H = 30 shift for shift.
# Usage: scripts/planner-sensitivity.sh [BUNKERLAB_BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/bunkerlab}
work=${TMPDIR:-/tmp}/bunkerlab-planner-sensitivity
mkdir -p "$work"
cp scenarios/roster.toml "$work/roster.toml"
studies=()
for k in 16 4 64; do
  for h in 30 60 120; do
    name="K$k-H$h"
    sed -e "s/^rollouts = 16 /rollouts = $k /" \
        -e "s/^horizon = 30 /horizon = $h /" \
        -e "s/^max_episodes = 2000 /max_episodes = 300 /" \
        -e "s/^grow = true/grow = false/" \
        -e "s/^name = \"paper\"/name = \"planner-$name\"/" \
        scenarios/paper.toml > "$work/$name.toml"
    grep -q "^rollouts = $k " "$work/$name.toml" && grep -q "^horizon = $h " "$work/$name.toml" &&
      grep -q "^max_episodes = 300 " "$work/$name.toml" && grep -q "^grow = false" "$work/$name.toml" ||
      { echo "scenarios/paper.toml changed: cannot set K, H" >&2; exit 1; }
    "$bin" sweep "$work/$name.toml" --agents mc-planner --layouts 12b1p --out "$work/$name"
    studies+=("$work/$name")
  done
done
"$bin" compare "${studies[@]}" --out reports/planner-sensitivity
