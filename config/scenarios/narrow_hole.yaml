# The narrow hole (the paper's case for the soft MPC: "a homogeneous restriction of the task
# space, for example a narrow hole along the length of the arm"): a 1 cm plate at the middle
# connector with a 3 cm hole the arm hangs through, while the tip tracks a 5 cm circle below
# it. The upper segment must stay nearly straight (its connector may move ~1.5 cm before its
# 14 mm radius meets the rim), so the circle is the lower segment's work. soft_mpc's joint set
# (Algorithm 1 on the plate) says so; a tip penalty cannot (the tip is far from the plate).
name: narrow_hole
arm: config/arms/sopra.yaml
plant:
  type: cvode
  step_s: 0.01
  options: {rtol: 1.0e-6, atol: 1.0e-8}
controller:
  type: soft_mpc
  rate_hz: 15
  options: {horizon: 7, pressure_states: {enabled: true}}
reference:
  type: circle
  centre_m: [0.0, 0.0, -0.28]
  radius_m: 0.05
  period_s: 10.0
  turns: 2
obstacles:
  - {shape: plate_with_hole, centre_m: [0.0, 0.0, -0.135], radius_m: 0.12, hole_radius_m: 0.03,
     half_height_m: 0.005}
settle_s: 1.0
seed: 1
initial: at_reference
metrics: {skip_s: 1.0}
