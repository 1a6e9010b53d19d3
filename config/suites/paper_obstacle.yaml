# Figure "obstacle": one obstacle on the circle. The penalised MPC (obstacle_mpc, here with the
# pressure states of pressure_mpc so it copes with the valves) against the same MPC without the
# obstacle term, on both plants (Bullet also collides with the sphere).
name: paper_obstacle
scenarios: [../scenarios/circle_obstacle.yaml]
controllers:
  - {type: obstacle_mpc, options: {pressure_states: {enabled: true}}}
  - {type: pressure_mpc}
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
