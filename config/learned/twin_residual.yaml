# Learned residual generalised force r(q, dq, u) = W phi((x - input_offset) / input_scale),
# x = [q; dq; u] (rad, rad/s, pseudo-pressures Pa), r in N m per curvature coordinate;
# std_nm: the residual std per coordinate (model/residual_model.h).
residual:
  nq: 4
  nu: 4
  features:
    type: polynomial
    monomials: [[], [0], [1], [2], [3], [4], [5], [6], [7], [8], [9], [10], [11]]
  input_offset: [0.0070818776995401891, 0.031498962366964998, 0.0045674511646669443, -0.067091147053548142, 0.0015003528223502358, 0.00075318132188667466, 0.00043187895815315357, -0.0047476823999278847, 136.95582276813715, 4317.7086001862772, 505.19905006181267, -1743.430460131814]
  input_scale: [0.21221274730425319, 0.19793400235049646, 0.29366938413233068, 0.3102846019416996, 0.99132753864558343, 0.86340430920476507, 1.0598917993074239, 0.94124856260514478, 14683.31837761532, 14267.095564922631, 12334.493021048002, 15668.927474128976]
  weights:
    - [0.0035449889355919804, 0.0070278709045445021, 0.0044309532984617298, -0.00078985086209403086, 0.0034136193712458961, 0.0022841200635214335, 0.0010636967637938609, -0.0031244806819753705, 0.0030730854031623656, -0.021786042473795071, 0.00028789254169030902, 0.014800075845944918, 0.0016516360872539356]
    - [-0.010624647665808356, -0.0038394665965287428, 0.012969340658205377, -0.0027968247440467624, 0.0051386782836268935, -0.00073185037408323816, 0.0044392484707450643, -0.0018551717610863852, -0.0084906594770677787, 0.00061839564830378554, -0.02618423630498215, 0.00055286573550769147, 0.01121455466340842]
    - [0.00032388805270594143, -0.0066571602561099324, -0.0012054250913154641, 0.00098361995442592938, 0.00071938060622817263, -0.001424144897796254, -0.00045506179227494344, 0.011712086085853078, 0.0014143062989113949, 0.0062878463355551303, 0.001965855449604099, -0.0017080652460611124, -0.00014517687693580512]
    - [0.0016704571558070914, -0.0026677917283132414, -0.010831424211076763, 0.0025325184353747021, 0.0014802557234605382, -0.00227076006838024, -0.0020138707209973756, 0.0010856152437465976, 0.010773960408845444, 0.0029179060233794143, 0.0094033793355057602, -0.0028830543076301127, -0.0066845417126745891]
  std_nm: [0.040346002737387456, 0.038890706636411511, 0.013425282412799359, 0.012891396620181975]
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
      physics_rmse_rad: 0.15999862387452404
      chosen: 6
      candidates:
        - {label: "equation_error, polynomial degree 2, inputs q, dq, u, ridge 0.001", rmse_rad: 0.16003568230511239, windows: 232, diverged: 103, eligible: false}
        - {label: "equation_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.27684187678382682, windows: 232, diverged: 7, eligible: false}
        - {label: "equation_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.25629492791482306, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.001", rmse_rad: 0.23435633369836187, windows: 232, diverged: 63, eligible: false}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.1", rmse_rad: 0.21987006778956242, windows: 232, diverged: 2, eligible: false}
        - {label: "equation_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.25839332430734691, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.11135463256998021, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.18109650306516248, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 2, inputs q, dq, u, ridge 0.01", rmse_rad: 0.11189294048313884, windows: 232, diverged: 91, eligible: false}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.19620953344149933, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.22103710842508598, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.01", rmse_rad: 0.18512128599173652, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.1", rmse_rad: 0.16262918013570696, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 2 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.22868317732201202, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 10 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.21220751563375737, windows: 232, diverged: 0, eligible: true}
    validate_rms_nm: [0.03268562248094023, 0.031463985414600555, 0.012901922155582923, 0.015555451828602022]
