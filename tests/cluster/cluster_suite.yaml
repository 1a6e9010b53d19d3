# The suite tests/cluster/slurm_test.sh runs as a Slurm job array (3 shards) and unsharded: four
# short runs of the noisy figure-8 whose summary rows must agree. The delay model is none, so the
# same scenario and seed give the same log except the measured solve times (experiments/README.md,
# "Files"); figure8_noisy's own delay is the measured solve time.
name: cluster_check
scenarios: [../../config/scenarios/figure8_noisy.yaml]
controllers:
  - {type: robust_mpc}
  - {type: quasi_static}
seeds: [1, 2]
overrides: {delay: {model: none}}
