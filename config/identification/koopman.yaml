# Options of `softmpc identify --fit koopman` (identification/koopman_fit.h): the lifted linear
# model z+ = A z + B u, tip = C z of model/koopman_model.h, fitted by EDMD (ridge least squares)
# on logs resampled to the model's period. SI units. Every key is optional; the in-class
# defaults (KoopmanFitOptions) mirror this file.
koopman_fit:
  dt_s: 0.06666666666666667  # the model's period: the MPC's (15 Hz)
  constant: true             # the observable 1 (gravity's and the valves' offsets)
  pressures: true            # the measured chamber pressures (as pseudo-pressures) as observables
  delays: 1                  # q and the applied command of the last `delays` periods
  features: rbf              # none | polynomial (monomials of q, degree 2..degree) | rbf
  degree: 2                  # polynomial: highest total degree (2..4)
  rbf_centres: 20            # rbf: Gaussian centres drawn from the fit data's scaled q
  rbf_width: 1.0             # rbf: width in scaled q (q minus its mean over its std)
  seed: 1                    # rbf: the draw of the centres
  ridge: 1.0e-6              # lambda, on the regressors scaled by their std (lambda N)
  max_gap_s: 0.2             # longer sample intervals split a log
