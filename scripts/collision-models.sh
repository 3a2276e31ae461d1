#!/usr/bin/env bash
# Makes the committed collision models of a scenario's layouts: Monte Carlo
# pair data (data/, not committed) and a fitted classifier per layout
# (models/cm-<layout>.json with its metrics JSON and reliability SVG).
# scenarios/paper.toml: the six one-press models; scenarios/two-presses.toml:
# the seven two-press ones.
# Usage: scripts/collision-models.sh [SCENARIO] [BUNKERLAB_BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-scenarios/paper.toml}
bin=${2:-target/release/bunkerlab}
# The scenario's one-line `layouts = ["7b1p", ...]`.
layouts=$(sed -n 's/^layouts = \[\(.*\)\]/\1/p' "$scenario" | tr -d '"' | tr ',' ' ')
mkdir -p data
for layout in $layouts; do
  "$bin" collision generate --scenario "$scenario" --layout "$layout" --out "data/cm-$layout.bin"
  "$bin" collision fit --scenario "$scenario" --data "data/cm-$layout.bin" --out "models/cm-$layout.json"
done
