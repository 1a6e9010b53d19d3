# Learned residual generalised force r(q, dq, u) = W phi((x - input_offset) / input_scale),
# x = [q; dq; u] (rad, rad/s, pseudo-pressures Pa), r in N m per curvature coordinate;
# std_nm: the residual std per coordinate (model/residual_model.h).
residual:
  nq: 4
  nu: 4
  features:
    type: polynomial
    monomials: [[], [0], [1], [2], [3], [4], [5], [6], [7], [8], [9], [10], [11]]
  input_offset: [0.0098723787419056352, 0.031055026265925614, 0.0027629190995472328, -0.066282037745557507, 0.0015038385339383883, 0.0008995276756514532, 0.001821842147398306, -0.0038218534890836842, 136.95576184476218, 4317.7087267537845, 505.19898549831612, -1743.4304409037704]
  input_scale: [0.2134492351378238, 0.19935348106074224, 0.29948189321746849, 0.31914697410056042, 1.053010610329677, 0.91234102500750736, 1.2596373153668117, 1.0924506930170017, 14683.3183370563, 14267.095587095138, 12334.492811913164, 15668.927454168941]
  weights:
    - [0.0091855034081119898, 0.0064352539307003954, -0.0017071824429209671, -0.002759639706184795, 0.003617305311383121, 0.0021877517675895561, -0.00077024162255063915, 0.0024610698698025722, -0.0011381485715678639, -0.010946570044701762, 0.0091582248732211199, 0.011408888810881234, -0.0040392213276056873]
    - [-0.0065033136397285802, 0.0038661679276556062, 0.0049523448888217445, 0.00054959762707322871, 0.0079237206590193222, -0.0013298789302270072, 0.0023498177293454717, -0.0074263436763613508, -0.0068265039553426802, -0.0030371102324045496, -0.0080368079846303633, -0.0029991805421293099, 0.0028906762070780518]
    - [0.0021201833773317733, -0.0037327859074613558, 0.0014398668423366598, 0.0011274862228217157, -0.00048452545428176344, -0.002550252240628742, -0.00062319458357909605, 0.0096214498351532493, -0.00073895736871931121, 0.0034971092780651065, 0.0010114796510477938, 0.001179130446767124, -0.00058923817128320784]
    - [-0.00011153731572950513, 0.0020708126441128698, -0.012238839067197884, -0.0031898447733492243, 0.0082340183182830033, 0.00020641517986693585, -0.00082845054001422561, -0.0011656981295769726, 0.012728737664113712, -0.0026131949543353431, 0.012084290463305884, 0.00082137707389919371, -0.0074434745554211069]
  std_nm: [0.037925906271407801, 0.040780504436714708, 0.019265877287041027, 0.012921497524927834]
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
      physics_rmse_rad: 0.16653004231577859
      chosen: 6
      candidates:
        - {label: "equation_error, polynomial degree 2, inputs q, dq, u, ridge 0.001", rmse_rad: 0.15932046794853, windows: 232, diverged: 105, eligible: false}
        - {label: "equation_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.31638292359958597, windows: 232, diverged: 5, eligible: false}
        - {label: "equation_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.26691185338312989, windows: 232, diverged: 0, eligible: true}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.001", rmse_rad: 0.23430104249508529, windows: 232, diverged: 67, eligible: false}
        - {label: "equation_error, polynomial degree 2, inputs q, u, ridge 0.1", rmse_rad: 0.21365090871103565, windows: 232, diverged: 4, eligible: false}
        - {label: "equation_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.28355359080162795, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.11006947638983018, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 1, inputs q, u, ridge 0.001", rmse_rad: 0.18321754109207522, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, polynomial degree 2, inputs q, dq, u, ridge 0.01", rmse_rad: 0.12403517003150265, windows: 232, diverged: 69, eligible: false}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, dq, u, ridge 0.001", rmse_rad: 0.1960730970288313, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.22223292225566277, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.01", rmse_rad: 0.18227425162657693, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 5 seed 1, inputs q, u, ridge 0.1", rmse_rad: 0.16597539219552507, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 2 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.21779073470837992, windows: 232, diverged: 0, eligible: true}
        - {label: "prediction_error, fourier 200 bandwidth 10 seed 1, inputs q, u, ridge 0.001", rmse_rad: 0.20381548902315136, windows: 232, diverged: 0, eligible: true}
    validate_rms_nm: [0.032821966363312242, 0.044765002062703757, 0.020328608778444095, 0.015381296433909231]
