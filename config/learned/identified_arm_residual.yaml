# Learned residual generalised force r(q, dq, u) = W phi((x - input_offset) / input_scale),
# x = [q; dq; u] (rad, rad/s, pseudo-pressures Pa), r in N m per curvature coordinate;
# std_nm: the residual std per coordinate (model/residual_model.h).
residual:
  nq: 4
  nu: 4
  features:
    type: polynomial
    monomials: [[], [0], [1], [2], [3], [4], [5], [6], [7], [8], [9], [10], [11]]
  input_offset: [0.005140471309794818, 0.058753358448702143, 0.0079416592764444682, -0.066078985022211822, 0.00058937225203413576, -0.00086471293059648779, 0.0021325945458982769, -0.0025151818714038085, 469.50421505137359, 4460.6919984908673, 658.66257977088526, -1632.0815773904565]
  input_scale: [0.19624663957952496, 0.18739880811254386, 0.22583216603946574, 0.25825613499481237, 0.73945512916676759, 0.67695184927870955, 0.42240073750054841, 0.50908751928313345, 15057.900669808976, 14602.767994840404, 12710.834273177532, 16092.441771973095]
  weights:
    - [3.2231051427368135e-06, 0.010543161286499503, 0.00039689824647545969, 0.0028552885963964128, -7.217455042393987e-05, 0.0020742805537840386, -9.6256293785233277e-05, 0.0016517411314034165, -0.00033004186235462509, -0.0094140656680416733, -0.00051944406148271951, -0.0024459875350978941, 0.00011719321144514229]
    - [-2.0955580225215844e-05, 0.00010792511819217108, 0.011427884799324543, -1.3102212111276078e-05, 0.0017265782847040207, 0.00019726680896284959, 0.0022892474414459153, 4.3087512239658597e-05, 0.00074485028116951597, -9.5317366343328214e-05, -0.011026728838399055, 1.8577394961803736e-05, -0.00094100677062291973]
    - [-1.5748139147880141e-05, 0.0012980525237346135, 3.9335943597531222e-05, 0.0014396816310967835, 1.2844823507505542e-05, 0.00013185531979436794, -3.6025267697753878e-05, 0.00098541845316701309, -3.9668805123182967e-05, -0.00066147503826993639, -5.8211924729070175e-05, -0.0015180293101340002, -2.9917880543429182e-05]
    - [-1.1319180552391707e-05, -7.9927306702661568e-05, 0.0016665647663665769, 4.7215012939767436e-05, 0.0012268166626549178, 1.8030360579834236e-05, 0.00024428040970306822, 5.5493897464812771e-05, 0.00084601387645362892, 0.00010193990777591698, -0.0012125254112932326, -6.8645920878636533e-05, -0.0013301840866228761]
  std_nm: [0.0022081023838655708, 0.00212632910194087, 0.00045617004228829574, 0.00042288813728067479]
  fit:
    arm: "config/arms/sopra_identified.yaml"
    logs:
      - "data/excitation/identified_arm_multisine_s101.csv"
      - "data/excitation/identified_arm_steps_s102.csv"
    validate:
      - "data/excitation/identified_arm_chirp_s103.csv"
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
        - "data/excitation/identified_arm_multisine_s101.csv"
        - "data/excitation/identified_arm_steps_s102.csv"
      physics_rmse_rad: 0.081833051353501177
      chosen: 1
      candidates:
        - {label: "equation_error, polynomial degree 2, inputs q, dq, u, ridge 0.001", rmse_rad: 0.18456534175500189, windows: 232, diverged: 8, eligible: false}
        - {label: "equation_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.082197986917493804, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.08486682147732301, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.001", rmse_rad: 0.085942313730946893, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.1", rmse_rad: 0.084092006643146533, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.08776024699718861, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.087733409841126403, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.087158185383702361, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 2, inputs q, dq, u, ridge 0.01", rmse_rad: 0.19579486848021824, windows: 232, diverged: 31, eligible: false}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.10140862110448627, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.092257883930555229, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.01", rmse_rad: 0.091323726885524384, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.1", rmse_rad: 0.090198872480167752, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 2 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.096241009707877911, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 10 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.091776086470311144, windows: 232, diverged: 0, eligible: true}
    validate_rms_nm: [0.00092604281809813597, 0.0011146896840667085, 0.00020535074176182384, 0.0002457650927485629]
