# What made cvode_nominal_multisine_s101.csv (softmpc excite)
excitation:
  plant_name: "cvode_nominal"
  plant: "cvode"
  plant_config: "config/learned/plants/cvode.yaml"
  arm: "config/arms/sopra.yaml"
  kind: "multisine"
  seed: 101
  duration_s: 30
  sample_time_s: 0.02
