# The CVODE plant of the figure learned for `softmpc excite` (scripts/fit_learned_models.sh): the
# tolerances config/suites/paper_learned.yaml runs it with (the arm is excite's --arm).
rtol: 1.0e-6
atol: 1.0e-8
