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
# How the options are chosen (identification/koopman_fit.h, KoopmanSelectionOptions): cv fits
# each candidate on all --log files but one and scores its open-loop prediction RMSE of q on the
# one left out (never a --validate file), chooses the eligible candidate with the lowest RMSE
# pooled over the folds, and refits it on all --log files. Each candidate is the koopman_fit
# options above with the keys it sets changed (constant, pressures, delays, features, degree,
# rbf_centres, rbf_width, seed, ridge). `identify --select none`: the koopman_fit options as they
# are. A file without `selection:` means method none.
selection:
  method: cv
  horizon_s: 0.5            # the score: prediction RMSE at this horizon on the left-out log
  stride_s: 0.25            # windows every stride_s (as identify's --validate report)
  candidates:
    - {features: none}
    - {features: none, delays: 2}
    - {features: polynomial, degree: 2}
    - {}                                   # rbf 20, width 1, 1 delay, ridge 1e-6 (as above)
    - {rbf_centres: 40}
    - {rbf_width: 0.5}
    - {rbf_width: 2.0}
    - {delays: 2}
    - {ridge: 1.0e-4}
    - {pressures: false}
