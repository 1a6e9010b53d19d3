# Learned residual generalised force r(q, dq, u) = W phi((x - input_offset) / input_scale),
# x = [q; dq; u] (rad, rad/s, pseudo-pressures Pa), r in N m per curvature coordinate;
# std_nm: the residual std per coordinate (model/residual_model.h).
residual:
  nq: 4
  nu: 4
  features:
    type: polynomial
    monomials: [[], [0], [1], [2], [3], [4], [5], [6], [7], [8], [9], [10], [11]]
  input_offset: [0.0078088928202269189, 0.047001905889046756, 0.013773526372109617, -0.067278713127764442, 0.00039778489891179703, -2.0097521950274299e-05, 0.00029188129049702403, -0.0068620214866752117, 136.95577829461322, 4317.7077143995293, 505.19920943298303, -1743.430455006486]
  input_scale: [0.19449306549070047, 0.18428138578098735, 0.24469885655110896, 0.2512849727264288, 0.76453094134571842, 0.69776860990242928, 0.48332455879538994, 0.62766729264772847, 14683.316613413364, 14267.093542976945, 12334.491191015011, 15668.924374160813]
  weights:
    - [0.0050200116230363079, 0.00083089115804083893, -0.0022514807662893698, 0.0016491271993214589, -0.0093187463059243199, -0.0024516596577507928, 0.00050929610019627989, -0.0013005806013411442, -0.00084296181264178636, -0.0055799744066982997, 0.00091857425805242201, 0.0077660941399377275, 0.0085762160907377882]
    - [-0.005074562161738955, 0.0038247786032105202, -0.00035730540243246196, -0.0034609887818049384, -0.0010296984983169583, 0.0039960716945953807, 0.00089464329958327527, -0.0014097331091302077, -0.0067628028714018292, -0.0025618245562510789, -0.010069783656888986, 0.0025415472252954844, 0.010652619234400394]
    - [0.00079232152649766525, -0.013560229718136713, 0.0001225523269892993, 0.0087069624904004776, -0.0020298037330924034, -0.0043759695593769375, 6.9988351223953724e-05, 0.0072967435917774071, -0.00023843745569824775, 0.016237810004326312, -0.00052138565160236156, -0.0081177878459982051, 0.0021194542362599489]
    - [-0.00010953636288150195, 0.0014039605467881587, -0.01171481105150312, -0.0012923045080590761, 0.0070392736625035039, 0.00048298755126616796, -0.0035507295951832168, -0.00065478977321938828, 0.0078595110473935886, -0.00027235179914364936, 0.013443952717200416, 0.0015128443690903765, -0.0092373101858782246]
  std_nm: [0.022684371694111038, 0.021817045735322987, 0.0051269364544998799, 0.0064967918102258855]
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
      physics_rmse_rad: 0.12475678817167181
      chosen: 6
      candidates:
        - {label: "equation_error, polynomial degree 2, inputs q, dq, u, ridge 0.001", rmse_rad: 0.13858877053182345, windows: 232, diverged: 85, eligible: false}
        - {label: "equation_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.17587357313317054, windows: 232, diverged: 6, eligible: false}
        - {label: "equation_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.15559173573933821, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.001", rmse_rad: 0.17529877581564648, windows: 232, diverged: 16, eligible: false}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.1", rmse_rad: 0.14215987720656878, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.16006121644203897, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.058869691762311049, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.13192528193827793, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 2, inputs q, dq, u, ridge 0.01", rmse_rad: 0.062512104482374667, windows: 232, diverged: 130, eligible: false}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.10659950554013697, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.17428316051175047, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.01", rmse_rad: 0.14061146636600344, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.1", rmse_rad: 0.12661022083718582, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 2 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.17073530810730592, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 10 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.14748294979922061, windows: 232, diverged: 0, eligible: true}
    validate_rms_nm: [0.023956385719139918, 0.022097360457841043, 0.0055781579622475926, 0.0072326592562464353]
