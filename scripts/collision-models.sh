#!/usr/bin/env bash
# Makes the committed collision models: Monte Carlo pair data (data/, not
# committed) and a fitted classifier per layout (models/cm-<layout>.json with
# its metrics JSON and reliability SVG).
# Usage: scripts/collision-models.sh [BUNKERLAB_BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/bunkerlab}
for layout in 7b1p 8b1p 9b1p 10b1p 11b1p 12b1p; do
  "$bin" collision generate --scenario scenarios/paper.toml --layout "$layout" --out "data/cm-$layout.bin"
  "$bin" collision fit --scenario scenarios/paper.toml --data "data/cm-$layout.bin" --out "models/cm-$layout.json"
done
