# CvodePlant: the full nonlinear augmented-rigid-body ODE of the arm, integrated by SUNDIALS
# CVODE (BDF, dense direct linear solver). State: q, q̇ and the chamber pressures.
# SI units throughout. Every key is optional; the values below are the defaults.
rtol: 1.0e-8          # relative tolerance
atol: 1.0e-10         # absolute tolerance on q (rad) and q̇ (rad/s)
atol_pa: 1.0e-4       # absolute tolerance on the chamber pressures (Pa)
max_steps: 200000     # internal steps allowed per integration piece
max_step_s: 0.0       # largest internal step (s); 0 = unlimited
# Parameter mismatch against the controller's model: a different arm file (empty: the
# controller's arm) and scale factors on it.
mismatch:
  arm_file: ""
  stiffness_scale: 1.0
  damping_scale: 1.0
  mass_scale: 1.0        # segment and connector masses
  actuation_scale: 1.0
# Valve dynamics: omit (or null) to use the arm file's `valves`; a value overrides every chamber.
valves:
  tau_s: null
  dead_time_s: null
  scale: 1.0             # multiplies every chamber's lag and dead time (after the overrides)
# Motion capture and pressure sensors: Gaussian noise, sample rate, seed.
sensor:
  rate_hz: 0.0           # 0: a fresh sample at every Measure()
  position_noise_m: 0.0
  rotation_noise_rad: 0.0
  pressure_noise_pa: 0.0
  seed: 1
