# Figure "two_obstacles" (the paper's figure of the simulation with two obstacles): two sparse
# obstacles at 180 and 90 degrees on the circle. The penalised MPC and the soft MPC on the
# offline joint set (each with the pressure states), the MPC without obstacle terms, and
# quasi-static, on both plants. Claims as
# for "obstacle" (config/suites/paper_obstacle.yaml).
name: paper_two_obstacles
scenarios: [../scenarios/circle_two_obstacles.yaml]
controllers:
  - {type: obstacle_mpc, options: {pressure_states: {enabled: true}}}
  - {type: soft_mpc, options: {pressure_states: {enabled: true}}}
  - {type: pressure_mpc}
  - {type: quasi_static}
  - {type: osc, rate_hz: 80}   # the lab's OSC with its potential field around the obstacles
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
