# Learned residual generalised force r(q, dq, u) = W phi((x - input_offset) / input_scale),
# x = [q; dq; u] (rad, rad/s, pseudo-pressures Pa), r in N m per curvature coordinate;
# std_nm: the residual std per coordinate (model/residual_model.h).
residual:
  nq: 4
  nu: 4
  features:
    type: polynomial
    monomials: [[], [0], [1], [2], [3], [4], [5], [6], [7], [8], [9], [10], [11]]
  input_offset: [0.011692462587204733, -0.039205798773088482, 0.009988784837437311, 0.049676028984107445, 4.4098017823921664e-05, 0.0014560910780623516, -0.00092787183984287583, 0.0011848924369589819, 1031.4797995408633, -2622.8747123041735, 1043.2870018196229, 2385.6104502936078]
  input_scale: [0.21393379058125381, 0.20130792861224842, 0.20571959868637582, 0.24418785778331958, 0.75407220769779704, 0.68304430139811356, 0.69954454487621043, 0.88724334906033997, 15100.662489397839, 14598.921946810755, 12666.346322038979, 16058.836041755965]
  weights:
    - [-2.6158002340979033e-06, -8.0410372268633831e-05, -3.2639655956288904e-05, -3.6584939793256834e-05, -1.3946893525671291e-05, 2.5432908771351414e-05, 2.429580420545289e-06, 1.2402027531702762e-06, 7.7114859469175656e-06, 2.9429270145301344e-05, 3.6062087010261221e-05, 1.9148259984261357e-05, 8.7631724864589933e-06]
    - [-2.3642678166691909e-06, 1.1236372516080483e-05, -4.6695076218904065e-05, 7.2337094411755879e-06, -4.6419401452334641e-06, -6.9696934746773089e-07, 1.2550993607955826e-05, 1.4325129655293621e-05, 2.4938763915320502e-06, -1.9627327928261626e-05, 1.8106985060645598e-05, -3.9009233140036142e-06, -1.6425304863103383e-07]
    - [-2.0885931788173773e-07, 1.1152094369534174e-05, -4.3547942589827568e-06, -5.0466353592691911e-05, -7.834532099222207e-06, 1.8008513496026557e-05, 2.7840614307068628e-06, 8.2784193169346488e-06, 7.5753229103048628e-07, -2.9149768274103388e-05, -3.0880960480531973e-06, 3.6048777367142667e-05, 9.646133688140328e-06]
    - [-4.9218855653206938e-07, 1.9515087041795004e-05, 2.6641869891964726e-06, 1.9437364932149898e-05, -6.2305968532064927e-05, 3.3470909839634361e-06, 7.677763670635678e-06, 4.8115459198710648e-06, 9.9934692745703075e-06, -8.0546472532231738e-06, -2.254778329511987e-05, -1.3955701053301481e-05, 4.793983789380679e-05]
  std_nm: [0.0018164116559004899, 0.0018614371292897808, 0.0004661257376199532, 0.00046897181455303135]
  fit:
    arm: "config/arms/sopra.yaml"
    logs:
      - "data/excitation/cvode_nominal_multisine_s101.csv"
      - "data/excitation/cvode_nominal_steps_s102.csv"
    validate:
      - "data/excitation/cvode_nominal_chirp_s103.csv"
    options: "config/identification/residual.yaml"
    target: prediction_error
    window_s: 0.29999999999999999
    stride_s: 0.10000000000000001
    features: polynomial
    use_velocity: true
    degree: 1
    seeds: []
    ridge: 0.001
    smoothing: {half_window_s: 0.10000000000000001, min_half_samples: 3, degree: 3}
    max_gap_s: 0.20000000000000001
    samples: 3002
    selection:
      method: cv
      horizon_s: 0.5
      stride_s: 0.25
      logs:
        - "data/excitation/cvode_nominal_multisine_s101.csv"
        - "data/excitation/cvode_nominal_steps_s102.csv"
      physics_rmse_rad: 0.00038154268166465556
      chosen: 6
      candidates:
        - {label: "equation_error, polynomial degree 2, inputs q, dq, u, ridge 0.001", rmse_rad: 0.0018015692185469317, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.0014284875513556183, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.0013151451073291052, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.001", rmse_rad: 0.0014852111347605221, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.1", rmse_rad: 0.00075479130993485587, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.0017250966987966945, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.00028718385248206648, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.00034260486684596159, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 2, inputs q, dq, u, ridge 0.01", rmse_rad: 0.00040605551119428401, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.00043489843401138485, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.00046550056362753693, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.01", rmse_rad: 0.00038105223782720432, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.1", rmse_rad: 0.00037664177075410007, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 2 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.00072428484995930688, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 10 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.00037175700069127772, windows: 232, diverged: 0, eligible: true}
    validate_rms_nm: [0.0004574431485646238, 0.00045254751081062858, 9.7349660586393846e-05, 0.00010452796827484508]
