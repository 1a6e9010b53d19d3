# What made twin_multisine_s101.csv (softmpc excite)
excitation:
  plant_name: "twin"
  plant: "twin"
  plant_config: "config/plants/twin.yaml"
  arm: "config/arms/sopra_identified.yaml"
  kind: "multisine"
  seed: 101
  duration_s: 30
  sample_time_s: 0.02
