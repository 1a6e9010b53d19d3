# Several seeds of the noisy figure-8 and the circle, MPC vs quasi-static, on CVODE: a small
# suite to try --jobs, --shard and merge on.
name: demo_seeds
scenarios: [../scenarios/figure8_noisy.yaml, ../scenarios/circle.yaml]
controllers:
  - {type: robust_mpc}
  - {type: quasi_static}
seeds: [1, 2, 3]
overrides: {duration_s: 8.0}
