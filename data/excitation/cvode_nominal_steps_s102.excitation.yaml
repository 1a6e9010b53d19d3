# What made cvode_nominal_steps_s102.csv (softmpc excite)
excitation:
  plant_name: "cvode_nominal"
  plant: "cvode"
  plant_config: "config/learned/plants/cvode.yaml"
  arm: "config/arms/sopra.yaml"
  kind: "steps"
  seed: 102
  duration_s: 30
  sample_time_s: 0.02
