# The paper's circle with the underactuated arm (config/arms/sopra_underactuated.yaml: 2 PCC
# sections per segment, 8 curvature coordinates, the same 6 chambers) as the controllers' model
# and the plant. Figure "underactuated" compares it with the one-section model on the same plants.
name: underactuated_circle
arm: config/arms/sopra_underactuated.yaml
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
