#!/usr/bin/env bash
# Regenerates config/arms/sopra_identified.yaml from the lab's real logs in data/sopra: the
# valves from the step log, then stiffness, damping, actuation gains and chamber directions from
# the closed-loop MPC logs (three held-out logs validate it). Needs a build (scripts/setup.sh).
#   scripts/identify_sopra.sh [OUT]      (default: config/arms/sopra_identified.yaml)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-config/arms/sopra_identified.yaml}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
bin=build/bin/softmpc
"$bin" identify --log data/sopra/valve_step_log.csv --fit pressure --out "$tmp/valves.yaml"
"$bin" identify --arm "$tmp/valves.yaml" --fit dynamics --directions --window 0.5 \
  --smoothing-window 0.1 \
  --log data/sopra/MPC_logger_4.csv data/sopra/MPC_logger_5.csv data/sopra/MPC_logger_hor72.csv \
        data/sopra/MPC_logger_longtime1.csv data/sopra/MPC_logger_pos51.csv \
  --validate data/sopra/MPC_logger_6.csv data/sopra/MPC_logger_hor73.csv \
             data/sopra/MPC_logger_longtime2.csv \
  --out "$tmp/identified.yaml"
{
  sed -n '1,6p' config/arms/sopra_identified.yaml 2>/dev/null | grep '^#' || true
  cat "$tmp/identified.yaml"
} > "$tmp/out.yaml"
mv "$tmp/out.yaml" "$out"
echo "wrote $out"
