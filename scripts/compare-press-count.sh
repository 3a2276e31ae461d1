#!/usr/bin/env bash
# Makes reports/compare-press-count/: the one-press paper study against the
# two-press study. Until the two-press policies are trained, the two-press
# study runs the rule-based agents only (greedy-high, greedy-dual and
# greedy-dual+cm, whose collision models are committed). Both sweeps resume
# a store they already hold.
# Usage: scripts/compare-press-count.sh [BUNKERLAB_BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/bunkerlab}
# A study is named by its folder in the comparison.
study=${TMPDIR:-/tmp}/bunkerlab-compare/two-presses
"$bin" sweep scenarios/paper.toml --out reports/paper
"$bin" sweep scenarios/two-presses.toml --agents greedy-high,greedy-dual,greedy-dual+cm --out "$study"
"$bin" compare reports/paper "$study" --out reports/compare-press-count
