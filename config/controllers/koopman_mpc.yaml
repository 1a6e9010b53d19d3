# Koopman MPC (issue 33): tip tracking on a lifted linear model fitted by EDMD
# (identify --fit koopman), one Riccati QP per step, the same pressure and rate limits and
# safe-command rules as every controller (controllers/koopman_mpc_controller.h). SI units: m, Pa,
# s. Every key is optional but model.koopman; the in-class defaults mirror this file.
type: koopman_mpc
period_s: 0.06666666666666667   # 15 Hz: must be the model's dt_s
horizon: 10                     # N
model:
  # The lifted model (relative: from the working directory, else from this file's directory):
  # fitted on the five fit logs of data/sopra (identification/README.md).
  koopman: ../koopman/sopra.yaml
weights:
  tip: 500.0                    # on |C z_k - r_k|^2, k = 1..N-1 (1/m^2)
  tip_terminal: 500.0           # at k = N (1/m^2)
  u: 1.0e-12                    # on |u_k|^2 (1/Pa^2)
  du: 1.0e-10                   # on |u_k - u_(k-1)|^2 (1/Pa^2)
du_max_pa: 10000.0              # |u_k - u_(k-1)| per entry (Pa), also for the applied command
solver:                         # the Riccati interior point (optimal_control/riccati_qp.h)
  max_iterations: 50
  tolerance: 1.0e-9
  polish: true
