# Several seeds of the noisy figure-8 and the circle, MPC vs quasi-static, on CVODE: a small
# suite to try --jobs, --shard and merge on.
# What it shows (robust_mpc about a third of quasi-static's error on figure8_noisy, thanks to its
# offset-free disturbance estimate): the table in experiments/README.md, "Run a suite", and its
# record docs/data/demo_seeds.csv (scripts/doc_tables.py update --out DIR after a run).
name: demo_seeds
scenarios: [../scenarios/figure8_noisy.yaml, ../scenarios/circle.yaml]
controllers:
  - {type: robust_mpc}
  - {type: quasi_static}
seeds: [1, 2, 3]
overrides: {duration_s: 8.0}
