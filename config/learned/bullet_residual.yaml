# Learned residual generalised force r(q, dq, u) = W phi((x - input_offset) / input_scale),
# x = [q; dq; u] (rad, rad/s, pseudo-pressures Pa), r in N m per curvature coordinate;
# std_nm: the residual std per coordinate (model/residual_model.h).
residual:
  nq: 4
  nu: 4
  features:
    type: polynomial
    monomials: [[], [0], [1], [2], [3], [4], [5], [6], [7], [8], [9], [10], [11]]
  input_offset: [0.013125006778519173, -0.041418772286999889, 0.011932235917325737, 0.050612371367854625, -2.9212718410953218e-05, 0.0015979035256327612, -0.0012334699003560012, 0.0014587181755419721, 1031.4798801551481, -2622.8747288035975, 1043.2871324513612, 2385.6105955629819]
  input_scale: [0.22923211058158904, 0.21617611732868811, 0.21600381698671678, 0.25999118661890502, 0.79011213896419019, 0.71221225417280298, 0.7345128784692605, 0.92683899790906499, 15100.664005872546, 14598.923083767393, 12666.347232311819, 16058.837490600259]
  weights:
    - [0.00049897236245557823, 0.007185647020009873, -0.00067432832677404454, 0.00076818841017016373, 0.001144846387671365, 0.0015693883877383721, 6.7124578844625826e-05, -0.00071691395590152884, 0.00018559461467612619, -0.0022846050095938035, 0.0010815768851313052, 0.00090581597698521227, -0.00097132205071333039]
    - [-0.00062985112193007732, -0.00012647796262634479, 0.0067377019613619844, -0.00064734698233070195, 0.00060954502877193554, -0.00034032728488607211, 0.0011668283391618563, 0.00019065439236305243, -0.00081200159276473803, -3.3724798954822173e-05, -0.0020731791564920225, 0.0005393661737161607, 0.0018767943140824397]
    - [0.00023682555305426067, 0.00097162959398622263, -0.00019660289869836121, 0.001337116066116291, 0.00029310673244885635, -0.00045621593697355495, 9.6527034099515203e-06, -4.9490223432641206e-05, 3.8309544947634552e-05, 0.00089842094351385551, 0.00027866540228901307, 0.00024538459533566138, -0.00023065939887996229]
    - [-4.377853975742208e-06, 1.5388171225563048e-05, 0.0009395620724167407, -0.0002566449996579797, 0.001243556924093169, -6.3052560149813813e-05, -0.0004446561059037147, 1.955589232581688e-05, -5.5577197328633116e-05, -8.1995129884297995e-05, 0.00080106366999860301, 0.00023892408273861783, 0.00076574606368195845]
  std_nm: [0.0026943972599812673, 0.0026168978392044403, 0.00065984357746308887, 0.00066477682879825296]
  fit:
    arm: "config/arms/sopra.yaml"
    logs:
      - "data/excitation/bullet_multisine_s101.csv"
      - "data/excitation/bullet_steps_s102.csv"
    validate:
      - "data/excitation/bullet_chirp_s103.csv"
    options: "config/identification/residual.yaml"
    target: equation_error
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
        - "data/excitation/bullet_multisine_s101.csv"
        - "data/excitation/bullet_steps_s102.csv"
      physics_rmse_rad: 0.018368256768088325
      chosen: 1
      candidates:
        - {label: "equation_error, polynomial degree 2, inputs q, dq, u, ridge 0.001", rmse_rad: 0.0061016777397246633, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.0047094849973535252, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.0055452397833963274, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.001", rmse_rad: 0.0063851736821058146, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.1", rmse_rad: 0.006399868325290335, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.0066699876303839625, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.0089198297324284588, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.0069826542882938944, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 2, inputs q, dq, u, ridge 0.01", rmse_rad: 0.011625590777326994, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.010706555467962333, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.0086609324509029206, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.01", rmse_rad: 0.0071954869759917458, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.1", rmse_rad: 0.0074505840734814663, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 2 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.014516997365192541, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 10 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.0073495895127046037, windows: 232, diverged: 0, eligible: true}
    validate_rms_nm: [0.0030363590396659747, 0.0030970014844675514, 0.0006785684378514419, 0.00078459216240771995]
