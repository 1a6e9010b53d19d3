# Operational-space control at the tip: the lab's OSC (Fischer et al. 2022; srl-ethz/3d-soft-trunk
# src/Controllers/OSC.cpp), on this model (controllers/osc_controller.h). SI units; every key is
# optional and the in-class defaults mirror this file. The lab's code works in mbar and divides
# its torque by 100; here torques are N*m and pressures Pa, so the gains below mean what they say:
#   xdd_d = rdd + kp*(r - x) + kd*(rd - J qd)   (m/s^2; |r - x| capped at error_saturation_m)
#   tau   = J^T Lambda xdd_d + (I - J^T Jbar^T)(-k_null qd) + g + K q,  u = A^+ tau
type: osc
period_s: 0.0125              # 80 Hz, the lab's rate for OSC
du_max_pa_per_s: 200000.0     # rate limit of the applied pseudo-pressures (safety, not tuning)
kp_per_s2: 170.0              # 1/s^2: a 1 cm error asks 1.7 m/s^2 (the lab's)
kd_per_s: 5.5                 # 1/s (the lab's)
error_saturation_m: 0.05      # the P term sees at most 5 cm of error (the lab's)
k_null_nms: 0.00055           # N*m*s/rad: null-space damping torque -k_null*qd (the lab's kd*1e-4)
null_space: kinematic         # kinematic: Jbar the damped pseudo-inverse (the lab's) | dynamic: B^-1 J^T Lambda
pinv_threshold: 0.05          # Jbar: singular values below this (m/rad) are damped (the lab's)
pinv_damping: 0.1             # Jbar: damping (m/rad) (the lab's)
inertia_threshold_per_kg: 1.0 # Lambda = damped inverse of J B^-1 J^T: eigenvalues (1/kg) below this are damped
inertia_damping_per_kg: 1.0   #   (not the lab's: it perturbs J near singularities; see the header)
potential_field:              # the lab's repulsive field around obstacles: strength/d along x - c while d < cutoff
  strength_m2ps2: 0.11
  cutoff_m: 0.5
  radius_m: 0.045             # for centres given without a radius (a scenario's spheres bring theirs)
obstacles:                    # centres the field pushes from; a scenario fills in its own obstacles
  centres_m: []
