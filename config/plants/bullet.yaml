# BulletPlant: a double-precision Bullet btMultiBody of short rigid links per segment with
# spherical joints, joint springs/dampers scaled to the PCC segment, distributed pressure
# moments, gravity and collision geometry. SI units. Every key is optional; values below are
# the defaults.
links_per_segment: 8          # bending joints (= rigid links) per segment
substep_s: 1.0e-4             # fixed internal step; Step(dt) takes ceil(dt/substep) equal substeps
twist_stiffness_ratio: 10.0   # twist spring of a joint / its bending spring (n·k_s)
twist_damping_ratio: 1.0      # twist damper of a joint / its bending damper (n·d_s)
damping_update_substeps: 10   # refresh of the mass matrix used by the implicit dampers
solver_iterations: 50         # Bullet constraint solver iterations (contacts)
obstacle_margin_m: 0.001      # collision margin of boxes, cylinders and plates
# Obstacles, world frame (z up, arm base at the origin, arm hanging along -z):
#   - {shape: sphere, centre_m: [x, y, z], radius_m: r}
#   - {shape: box, centre_m: [x, y, z], half_extents_m: [hx, hy, hz]}       (axis-aligned)
#   - {shape: cylinder, centre_m: [x, y, z], radius_m: r, half_height_m: h}  (axis along z)
#   - {shape: plate_with_hole, centre_m: [x, y, z], radius_m: r, hole_radius_m: rh,
#      half_height_m: h}          (annular plate about z, h = half its thickness)
obstacles: []
mismatch:
  arm_file: ""
  stiffness_scale: 1.0
  damping_scale: 1.0
  mass_scale: 1.0
  actuation_scale: 1.0
valves:
  tau_s: null
  dead_time_s: null
  scale: 1.0             # multiplies every chamber's lag and dead time (after the overrides)
sensor:
  rate_hz: 0.0
  position_noise_m: 0.0
  rotation_noise_rad: 0.0
  pressure_noise_pa: 0.0
  seed: 1
