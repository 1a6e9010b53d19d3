# Quasi-static baseline: damped least squares IK of the reference, static pressure
# A⁺(K q* + g(q*)), approached in small rate-limited steps; no dynamics. SI units.
type: quasi_static
period_s: 0.06666666666666667   # 15 Hz
du_max_pa: 3000.0               # per entry per step (Pa)
gain: 0.5                       # fraction of the remaining pressure error per step
ik:
  damping: 0.01
  max_iterations: 50
  tolerance_m: 1.0e-6
  max_step_rad: 0.2
