# Figure "two_obstacles": two sparse obstacles at 180 and 90 degrees on the circle; penalised MPC,
# MPC without the obstacle term, and quasi-static, on both plants.
name: paper_two_obstacles
scenarios: [../scenarios/circle_two_obstacles.yaml]
controllers:
  - {type: obstacle_mpc, options: {pressure_states: {enabled: true}}}
  - {type: pressure_mpc}
  - {type: quasi_static}
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
