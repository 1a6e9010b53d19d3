# Figure "narrow_hole" (not in the paper's figures; its case for the soft MPC, "a homogeneous
# restriction of the task space, for example a narrow hole along the length of the arm"): the
# arm through a 3 cm hole in a plate at the middle connector, the tip on a 5 cm circle below it.
# soft_mpc on the offline joint set (Algorithm 1 on the plate) against obstacle_mpc, whose
# penalty sees the plate as a cover of spheres at the tip only, and pressure_mpc without obstacle
# terms; each with the pressure states. On both plants (Bullet collides with the plate).
# Claims: soft_mpc keeps the whole arm out of the plate (CVODE: clearance at the logged q;
# Bullet: no contact rows) and tracks within 5 mm; pressure_mpc hits the plate.
name: paper_narrow_hole
scenarios: [../scenarios/narrow_hole.yaml]
controllers:
  - {type: soft_mpc, options: {pressure_states: {enabled: true}}}
  - {type: obstacle_mpc, options: {pressure_states: {enabled: true}}}
  - {type: pressure_mpc}
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
