# The paper's circle (the left half of its figure of the simulation with two obstacles): the
# default 10 cm circle at z = -0.26 m (needs about 52 kPa, inside the 65 kPa limit), two laps of
# 10 s, robust tube MPC at 15 Hz on the model-matched CVODE plant. Suites swap the controller
# and the plant.
name: circle
arm: config/arms/sopra.yaml
plant:
  type: cvode
  step_s: 0.01                 # plant integration between control instants (CVODE adapts inside)
  options:
    rtol: 1.0e-6
    atol: 1.0e-8
estimator: {type: default}     # the plants' StateEstimator on the mocap frames
controller:
  type: robust_mpc
  rate_hz: 15
  options: {horizon: 7}
reference:
  type: circle
  centre_m: [0.0, 0.0, -0.26]
  radius_m: 0.10
  period_s: 10.0
  turns: 2
  start_angle_deg: 0
settle_s: 1.0                  # run on for 1 s after the reference stops
seed: 1
delay: {model: none}
initial: at_reference          # start at rest, statically holding r(0)
metrics: {skip_s: 1.0, max_lag_s: 2.0}
