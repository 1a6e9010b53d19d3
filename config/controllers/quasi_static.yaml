# Quasi-static baseline (no dynamics). SI units. Every key is optional; the in-class defaults
# mirror this file.
#   closed_loop (the paper's baseline: "inverse kinematics ... and small iterative updates to
#     reduce the error"): each step the measured tip error e = r_0 - tip_meas is integrated into
#     a task-space offset o <- o + feedback_gain*e (|o| <= max_offset_m, anti-windup), then the
#     feedforward step below runs for the target r_0 + o (integral action: no steady bias).
#   feedforward: IK of the target, static pressure u* = A^+(K q* + g(q*)), approached by
#     u <- u_prev + gain*(u* - u_prev), rate-limited, inside the hexagons (open loop on r_0: a
#     model error stays as a bias).
type: quasi_static
mode: closed_loop
period_s: 0.06666666666666667   # 15 Hz
du_max_pa: 3000.0               # per entry per step (Pa)
feedback_gain: 0.2              # closed_loop: fraction of the tip error integrated per step
max_offset_m: 0.05              # closed_loop: bound on the integrated offset (m)
gain: 0.5                       # fraction of the remaining pressure error per step
ik:                             # damped least squares IK of the target
  damping: 0.01
  max_iterations: 50
  tolerance_m: 1.0e-6
  max_step_rad: 0.2
