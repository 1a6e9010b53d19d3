# The paper's circle with one obstacle at end-effector level (its figure of the simulation with
# one obstacle): a 2 cm sphere on the default circle at 135 degrees. The penalised MPC
# (obstacle_mpc) should go around it; robust_mpc (no obstacle term) runs through it as the
# reference does.
name: circle_obstacle
arm: config/arms/sopra.yaml
plant:
  type: cvode
  step_s: 0.01
  options: {rtol: 1.0e-6, atol: 1.0e-8}
controller:
  type: obstacle_mpc
  rate_hz: 15
  options: {horizon: 7, pressure_states: {enabled: true}}
reference:
  type: circle
  centre_m: [0.0, 0.0, -0.26]
  radius_m: 0.10
  period_s: 10.0
  turns: 2
obstacles:
  - {centre_m: [-0.0707106781, 0.0707106781, -0.26], radius_m: 0.02}   # 135 degrees
settle_s: 1.0
seed: 1
initial: at_reference
metrics: {skip_s: 1.0}
