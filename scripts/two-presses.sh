#!/usr/bin/env bash
# Makes reports/two-presses/ (how many containers can two presses serve?
# every agent of the paper study on 12b2p ... 24b2p, its summary beside the
# one-press answers of reports/paper), reports/compare-press-count/ (the
# same 12 containers with one press and with two, metric by metric) and
# reports/compare-per-press/ (the two studies at equal containers per
# press). Needs the
# committed policies and collision models of both studies; every sweep
# resumes a store it already holds.
# Usage: scripts/two-presses.sh [BUNKERLAB_BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/bunkerlab}
"$bin" sweep scenarios/paper.toml --out reports/paper
"$bin" sweep scenarios/two-presses.toml --out reports/two-presses --beside reports/paper
"$bin" compare reports/paper reports/two-presses --match containers --out reports/compare-press-count
"$bin" compare reports/paper reports/two-presses --out reports/compare-per-press
