# Learned residual generalised force r(q, dq, u) = W phi((x - input_offset) / input_scale),
# x = [q; dq; u] (rad, rad/s, pseudo-pressures Pa), r in N m per curvature coordinate;
# std_nm: the residual std per coordinate (model/residual_model.h).
residual:
  nq: 4
  nu: 4
  features:
    type: polynomial
    monomials: [[], [0], [1], [2], [3], [4], [5], [6], [7], [8], [9], [10], [11]]
  input_offset: [0.012787681703794775, 0.030471532952186211, 0.001210511687711466, -0.062328159035540898, 0.0005068161973479675, 0.00018169111460334544, 0.0025233818949213071, -0.0044625471799922241, 136.95586751582886, 4317.7086284591569, 505.19923159283258, -1743.430545136611]
  input_scale: [0.21012930741948563, 0.19823404731280825, 0.27928275197027702, 0.29990427870981673, 0.98682114447922509, 0.87408786019751383, 1.0655408455634561, 1.0232222183732858, 14683.318523503487, 14267.095808656914, 12334.492860844939, 15668.927727544606]
  weights:
    - [0.0021742851275662833, 0.010882071061114653, 0.00027109342538236651, -0.00010773683031759657, 0.0046278428235435095, 0.0030919333463085815, -0.0018309407483601652, -0.0023696039607013749, 0.0039396768453842674, -0.023647751923783416, 0.0069560066105298184, 0.013765742462438188, 0.0011114698186722748]
    - [-0.01426812320069943, 0.00021363822661334041, 0.0081587476550942558, -0.0025013944051686969, 0.0025352026781974074, 0.00036889952255806562, 0.0043839084847592177, -0.0015205126891802538, -0.0060224570653249878, -0.0024882420815709127, -0.02227578110072782, 0.00043357079532220272, 0.010552109080005739]
    - [3.0727088556241691e-06, -0.0049184753386313281, 0.0002182482646860555, 0.0028613631521088529, 0.00065217514169852364, -0.0021089222609695594, -0.0007188293495168942, 0.01051039138405716, -2.8481377133376517e-06, 0.0037524895478636758, 0.0015325429140833459, -0.0023459040262432613, -0.00020431591295553587]
    - [-0.00098704832146450402, 9.1779806779149296e-05, -0.0085605869314996728, 0.00044756054155753878, 0.005535504463873955, 0.00036754337008741158, -0.00036378845616558456, 0.0019573963342762075, 0.01197102036517656, -0.0011490611125277606, 0.0069698087028060088, -0.0013563817061913843, -0.0065698315834510756]
  std_nm: [0.039508737534294104, 0.038324082260744387, 0.014128012604970314, 0.011846402352668477]
  fit:
    arm: "config/arms/sopra_identified.yaml"
    logs:
      - "data/excitation/twin_multisine_s101.csv"
      - "data/excitation/twin_steps_s102.csv"
    validate:
      - "data/excitation/twin_chirp_s103.csv"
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
        - "data/excitation/twin_multisine_s101.csv"
        - "data/excitation/twin_steps_s102.csv"
      physics_rmse_rad: 0.15502418602650408
      chosen: 6
      candidates:
        - {label: "equation_error, polynomial degree 2, inputs q, dq, u, ridge 0.001", rmse_rad: 0.11962472308145777, windows: 232, diverged: 110, eligible: false}
        - {label: "equation_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.25106550889532564, windows: 232, diverged: 8, eligible: false}
        - {label: "equation_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.24804827260099521, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.001", rmse_rad: 0.21883520354240257, windows: 232, diverged: 58, eligible: false}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.1", rmse_rad: 0.20433011800924727, windows: 232, diverged: 1, eligible: false}
        - {label: "equation_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.27927864905857958, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.10378912847021539, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.16475637863680029, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 2, inputs q, dq, u, ridge 0.01", rmse_rad: 0.10671487827590309, windows: 232, diverged: 76, eligible: false}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.17027832160020642, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.23134657186770813, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.01", rmse_rad: 0.17774819110920848, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.1", rmse_rad: 0.15525816901366665, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 2 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.21277554108604582, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 10 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.21749541739595449, windows: 232, diverged: 0, eligible: true}
    validate_rms_nm: [0.027570416994776119, 0.032111108908618229, 0.014791060374307144, 0.013929485202978027]
