# Figure "obstacle": one obstacle on the circle; penalised MPC vs robust MPC (no obstacle term),
# on both plants (Bullet also collides with the sphere).
name: paper_obstacle
scenarios: [../scenarios/circle_obstacle.yaml]
controllers:
  - {type: obstacle_mpc, options: {horizon: 7}}
  - {type: robust_mpc, options: {horizon: 7}}
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
