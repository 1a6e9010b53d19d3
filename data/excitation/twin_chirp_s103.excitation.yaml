# What made twin_chirp_s103.csv (softmpc excite)
excitation:
  plant_name: "twin"
  plant: "twin"
  plant_config: "config/plants/twin.yaml"
  arm: "config/arms/sopra_identified.yaml"
  kind: "chirp"
  seed: 103
  duration_s: 20
  sample_time_s: 0.02
