# Inverse-dynamics task-space control: the lab's IDCon (srl-ethz/3d-soft-trunk
# src/Controllers/IDCon.cpp), on this model (controllers/inverse_dynamics_controller.h). SI units;
# every key is optional and the in-class defaults mirror this file.
#   xdd_d = rdd + kp*(r - x) + kd*(rd - J qd)
#   qdd_ref = Jbar (xdd_d - Jdot qd) + (I - Jbar J)(-k_null qd)
#   tau = B qdd_ref + c + D qd + g + K q,  u = A^+ tau   (the lab: B qdd_ref + g + K q)
type: inverse_dynamics
period_s: 0.02                # 50 Hz, the lab's rate
du_max_pa_per_s: 200000.0     # rate limit of the applied pseudo-pressures (safety, not tuning)
kp_per_s2: 70.0               # 1/s^2 (the lab's)
kd_per_s: 5.5                 # 1/s (the lab's)
k_null_per_s: 5.5             # 1/s: null-space damping acceleration -k_null*qd (the lab's, its kd)
error_saturation_m: 0.0       # 0: no cap on the P term's error (the lab's)
pinv_threshold: 0.1           # Jbar: damped below this singular value (m/rad) (the lab's)
pinv_damping: 0.05            # m/rad (the lab's)
