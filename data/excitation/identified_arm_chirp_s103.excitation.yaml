# What made identified_arm_chirp_s103.csv (softmpc excite)
excitation:
  plant_name: "identified_arm"
  plant: "cvode"
  plant_config: "config/learned/plants/cvode.yaml"
  arm: "config/arms/sopra_identified.yaml"
  kind: "chirp"
  seed: 103
  duration_s: 20
  sample_time_s: 0.02
