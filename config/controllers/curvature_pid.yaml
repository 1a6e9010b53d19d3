# Curvature PID: the lab's PID (srl-ethz/3d-soft-trunk src/Controllers/PID.cpp), on this model
# (controllers/curvature_pid_controller.h). SI units; every key is optional and the in-class
# defaults mirror this file. Per bending coordinate of each segment, on the pseudo-pressure:
#   u = kp*e + z - kd*qd + A^+(g + K q),  e = q_ref - q (q_ref: IK of the reference), z += ki*e*T
# The lab: P only, kp = 0.2*K_u (Ziegler-Nichols), K_u = 3000, 2500 mbar/rad; in Pa: 6e4, 5e4.
# Ziegler-Nichols' PID (the lab's comment, T_u = 0.7 s) would be ki = 0.4*K_u/T_u = 1.7e5,
# 1.4e5 Pa/(rad s) and kd = 0.066*K_u*T_u = 1.4e4, 1.2e4 Pa s/rad.
type: curvature_pid
period_s: 0.02                # 50 Hz, the lab's default controller rate
du_max_pa_per_s: 200000.0     # rate limit of the applied pseudo-pressures (safety, not tuning)
kp_pa_per_rad: [60000.0, 50000.0]   # per segment, base first; one number applies to all
ki_pa_per_rad_s: 0.0                # off (the lab's)
kd_pa_s_per_rad: 0.0                # off (the lab's)
integral_limit_pa: 65000.0    # anti-windup bound on the integral, per entry
ik:                           # damped least squares IK of the reference
  damping: 0.01
  max_iterations: 50
  tolerance_m: 1.0e-6
  max_step_rad: 0.2
