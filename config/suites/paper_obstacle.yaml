# Figure "obstacle" (the paper's figure of the simulation with one obstacle): one obstacle on the
# circle. The paper's two options, each with the pressure states of pressure_mpc so it copes with the valves: the
# penalised MPC (obstacle_mpc) and the soft MPC on the offline joint set (soft_mpc, Algorithm
# 1); the same MPC without obstacle terms (pressure_mpc), which runs through the sphere as the
# reference does; and the quasi-static baseline. On both plants (Bullet collides with the
# sphere). Claims: the obstacle-aware MPCs keep the whole arm out of the sphere (CVODE: the
# clearance of the arm at its logged q; Bullet: no contact rows), the MPC without obstacle terms
# enters it, soft_mpc tracks more conservatively than obstacle_mpc away from the obstacle, and
# both keep path_ratio <= 1.15.
name: paper_obstacle
scenarios: [../scenarios/circle_obstacle.yaml]
controllers:
  - {type: obstacle_mpc, options: {pressure_states: {enabled: true}}}
  - {type: soft_mpc, options: {pressure_states: {enabled: true}}}
  - {type: pressure_mpc}
  - {type: quasi_static}
  - {type: osc, rate_hz: 80}   # the lab's OSC with its potential field around the obstacles
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
