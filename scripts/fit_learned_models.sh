#!/bin/bash
# The learned models of the figure learned (config/suites/paper_learned.yaml), per plant, from
# open-loop excitation runs of that plant (never circle or square runs):
#   data/excitation/<plant>_multisine_s101.csv, <plant>_steps_s102.csv   fit logs (30 s each)
#   data/excitation/<plant>_chirp_s103.csv                               held out (--validate, 20 s)
# at 50 Hz, pressures 0..50 kPa, multisine and chirp in 0.05..1 Hz
# each with its .excitation.yaml (what made it: plant name, kind, seed), then
#   config/learned/<plant>_residual.yaml   identify --fit residual of the controllers' model (the
#                                          plant's arm file; Bullet's: the PCC arm), options chosen
#                                          by leave-one-log-out CV on the two fit logs
#                                          (config/identification/residual.yaml's selection)
#   config/learned/<plant>_koopman.yaml    identify --fit koopman (config/identification/koopman.yaml),
#                                          C from the forward kinematics of the same arm
# The plant's sensor seed (noise, the twin's disturbance) is each excitation's seed.
# Usage (from the repository root): scripts/fit_learned_models.sh [BUILD_DIR] [REPORT_DIR]
# The reports of the fits go to REPORT_DIR (default /tmp/softmpc_learned_fits).
set -euo pipefail
build=${1:-build}
reports=${2:-/tmp/softmpc_learned_fits}
softmpc="$build/bin/softmpc"
mkdir -p data/excitation config/learned "$reports"
dt=0.02
# plant name, plant type, plant options file, arm (the plant's, the controllers' model's, the
# Koopman model's tip read-out)
plants=(
  "cvode_nominal cvode config/learned/plants/cvode.yaml config/arms/sopra.yaml"
  "identified_arm cvode config/learned/plants/cvode.yaml config/arms/sopra_identified.yaml"
  "bullet bullet config/plants/bullet.yaml config/arms/sopra.yaml"
  "twin twin config/plants/twin.yaml config/arms/sopra_identified.yaml"
)
for entry in "${plants[@]}"; do
  read -r name type options arm <<<"$entry"
  logs=()
  for run in "multisine 101 30" "steps 102 30" "chirp 103 20"; do
    read -r kind seed duration <<<"$run"
    log="data/excitation/${name}_${kind}_s${seed}.csv"
    "$softmpc" excite --arm "$arm" --plant "$type" --plant-config "$options" \
        --plant-name "$name" --kind "$kind" --seed "$seed" --duration "$duration" --dt "$dt" \
        --f-min 0.05 --f-max 1.0 --out "$log"
    logs+=("$log")
  done
  "$softmpc" identify --fit residual --arm "$arm" \
      --log "${logs[0]}" "${logs[1]}" --validate "${logs[2]}" --horizons 0.1 0.5 2 -q \
      --out "config/learned/${name}_residual.yaml" > "$reports/${name}_residual.txt"
  "$softmpc" identify --fit koopman --arm "$arm" \
      --log "${logs[0]}" "${logs[1]}" --validate "${logs[2]}" --horizons 0.1 0.5 2 -q \
      --out "config/learned/${name}_koopman.yaml" > "$reports/${name}_koopman.txt"
done
