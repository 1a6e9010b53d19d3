# The paper's two sparse obstacles (the right half of its figure of the simulation with two
# obstacles). The paper put them at (-0.14, 0) and (0, 0.14) m on its circle, i.e. at 180 and
# 90 degrees; ours sit at the same angles on our 10 cm circle: (-0.10, 0) and (0, 0.10) m at
# z = -0.26 m.
name: circle_two_obstacles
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
  - {centre_m: [-0.10, 0.0, -0.26], radius_m: 0.02}    # 180 degrees
  - {centre_m: [0.0, 0.10, -0.26], radius_m: 0.02}     # 90 degrees
settle_s: 1.0
seed: 1
initial: at_reference
metrics: {skip_s: 1.0}
