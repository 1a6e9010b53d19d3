#!/usr/bin/env bash
# Sets up (packages + Release build) and runs the main job: the paper's circle experiment
# (robust tube MPC and pressure-state MPC against the quasi-static baseline, on the CVODE plant
# with and without valve dynamics and on the Bullet plant). Prints the comparison table and
# writes CSV (summary.csv, per-run time series), Markdown and plots under OUT (default
# out/paper, replaced if it exists).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/paper}
scripts/setup.sh build
build/bin/softmpc paper --only circle --out "$out" --force
