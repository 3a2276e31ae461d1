#!/usr/bin/env bash
# Makes reports/planner-value/ (issue 35, docs/planner.md): the planner with
# each way of valuing the state a rollout ends in, and with each reward
# phase, against greedy-dual, paired shift for shift on the same shifts
# (scripts/planner-margin.py: shift s is `simulate --episodes 1 --seed s`).
# "today" is the shipped planner (reward phase 1, no terminal value); "p2"
# the reward phase 2 of before; "c1" the content value (1, 1); "ne2" the
# next-empty value (2, 0.99); "v0.5" a trained PPO-CL seed's critic at
# weight 0.5 (paper layouts, where the policies are committed).
# Usage: scripts/planner-value.sh [BUNKERLAB_BINARY] [SHIFTS]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/bunkerlab}
shifts=${2:-200}
out=reports/planner-value
mkdir -p "$out"
run() { # NAME SCENARIO LAYOUT SETTINGS [CRITIC]
  local critic=()
  if [ $# -ge 5 ]; then critic=(--critic "$5"); fi
  scripts/planner-margin.py --bunkerlab "$bin" --scenario "$2" --layout "$3" \
    --shifts "$shifts" --settings "$4" "${critic[@]}" > "$out/$1.md"
  echo "wrote $out/$1.md"
}
plant=scenarios/example-plant/plant-study.toml
for layout in 4b1p 5b1p 6b1p; do
  run "example-plant-$layout" "$plant" "$layout" gd,today,p2,c1,ne2,p2-c1
done
for layout in 9b1p 12b1p; do
  run "paper-$layout" scenarios/paper.toml "$layout" gd,today,p2,c1,ne2,v0.5 \
    "models/$layout/ppo-cl/seed0.safetensors"
done
run two-presses-24b2p scenarios/two-presses.toml 24b2p gd,today,p2,c1
{
  echo "# The planner's terminal value and reward phase, paired with greedy-dual"
  echo
  echo "Made by \`scripts/planner-value.sh\` ($shifts shifts per row; every row of a"
  echo "file meets the same shifts, so each Δ is the mean ± SE of the shift-by-shift"
  echo "difference). Settings: \`gd\` greedy-dual; \`today\` the shipped planner"
  echo "(reward phase 1, no terminal value); \`p2\` reward phase 2, the default"
  echo "before issue 35; \`c1\` the content value at weight 1, γ 1; \`ne2\` the"
  echo "next-empty value at weight 2, γ 0.99; \`v0.5\` the critic of"
  echo "\`models/<layout>/ppo-cl/seed0\` at weight 0.5. What each means and what the"
  echo "numbers say: [docs/planner.md](../../docs/planner.md). The sizing answers"
  echo "with the shipped planner are in reports/paper, reports/two-presses and"
  echo "reports/example-plant."
  for f in "$out"/example-plant-*.md "$out"/paper-*.md "$out"/two-presses-*.md; do
    echo
    echo "## $(basename "$f" .md)"
    echo
    cat "$f"
  done
} > "$out/README.md"
echo "wrote $out/README.md"
