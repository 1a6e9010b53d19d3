# Several seeds of the noisy figure-8 and the circle, MPC vs quasi-static, on CVODE: a small
# suite to try --jobs, --shard and merge on.
# What it shows (measured with this version, 8 s runs): on figure8_noisy (mocap noise, a plant
# 20 % softer than the controller's model) robust_mpc tracks at 3.1 mm RMSE (2.9-3.3 mm over the
# seeds) against quasi-static's 10.3 mm (8.6-11.7 mm); on the circle 0.45 mm against 3.6 mm.
# The margin on the softer plant is robust_mpc's offset-free disturbance estimate: with
# controller.options.disturbance.enabled=false (as in the paper) seed 1 of figure8_noisy
# tracks at 10.2 mm, no better than quasi-static's 8.6 mm (experiments/README.md).
name: demo_seeds
scenarios: [../scenarios/figure8_noisy.yaml, ../scenarios/circle.yaml]
controllers:
  - {type: robust_mpc}
  - {type: quasi_static}
seeds: [1, 2, 3]
overrides: {duration_s: 8.0}
