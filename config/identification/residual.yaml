# Options of `softmpc identify --fit residual` (identification/residual_fit.h): the learned
# residual generalised force r(q, dq, u) of the --arm's equation of motion, a ridge regression on
# features of the scaled inputs x = [q; dq; u]. SI units. Every key is optional; the in-class
# defaults (ResidualFitOptions) mirror this file.
residual_fit:
  target: prediction_error  # equation_error (ridge on B q'' + c + g + K q + D q' - A u of smoothed
                            # derivatives) | prediction_error (first-order open-loop fit over windows)
  window_s: 0.3             # prediction_error: window length (s)
  stride_s: 0.1             # prediction_error: window spacing (s)
  features: fourier         # polynomial | fourier (random Fourier features)
  degree: 2                 # polynomial: total degree of the monomials (1..4)
  fourier_features: 200     # fourier: number of features M
  fourier_bandwidth: 5.0    # fourier: omega ~ N(0, I / bandwidth^2) in scaled inputs
  seed: 1                   # fourier: the draw of omega and the phases
  ridge: 1.0e-3             # lambda, relative to the mean feature power (lambda N)
  use_velocity: false       # false: features of (q, u) only (no learned damping)
  min_input_scale: 1.0e-6   # floor of each input's std (a constant input)
  max_gap_s: 0.2            # longer sample intervals split a log
  smoothing:                # q, dq, ddq of the logs (identification/smoothing.h)
    half_window_s: 0.1      # as the arm's identification on data/sopra (--smoothing-window 0.1)
    min_half_samples: 3
    degree: 3
# How the options are chosen (identification/residual_fit.h, ResidualSelectionOptions): cv
# fits each candidate on all --log files but one and scores its open-loop prediction RMSE of q
# on the one left out (never a --validate file), chooses the eligible candidate with the lowest
# RMSE pooled over the folds, and refits it on all --log files. Each candidate is the
# residual_fit options above with the keys it sets changed (target, features, degree,
# fourier_features, fourier_bandwidth, seed, ridge, use_velocity). `identify --select none`: the
# residual_fit options as they are. A file without `selection:` means method none.
selection:
  method: cv
  horizon_s: 0.5            # the score: prediction RMSE at this horizon on the left-out log
  stride_s: 0.25            # windows every stride_s (as identify's --validate report)
  candidates:
    - {target: equation_error, features: polynomial, degree: 2, use_velocity: true}
    - {target: equation_error, features: polynomial, degree: 1, use_velocity: true}
    - {target: equation_error, features: polynomial, degree: 1}
    - {target: equation_error, features: polynomial, degree: 2}
    - {target: equation_error, features: polynomial, degree: 2, ridge: 0.1}
    - {target: equation_error, features: fourier}
    - {target: prediction_error, features: polynomial, degree: 1, use_velocity: true}
    - {target: prediction_error, features: polynomial, degree: 1}
    - {target: prediction_error, features: polynomial, degree: 2, use_velocity: true, ridge: 0.01}
    - {target: prediction_error, features: fourier, use_velocity: true}
    - {target: prediction_error, features: fourier}
    - {target: prediction_error, features: fourier, ridge: 0.01}
    - {target: prediction_error, features: fourier, ridge: 0.1}
    - {target: prediction_error, features: fourier, fourier_bandwidth: 2}
    - {target: prediction_error, features: fourier, fourier_bandwidth: 10}
