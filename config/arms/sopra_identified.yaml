# SoPrA as identified from the lab's real logs (data/sopra): valves fitted on valve_step_log.csv,
# bending stiffness, damping, actuation gains and chamber directions fitted on the closed-loop
# MPC_logger_{4,5,hor72,longtime1,pos51}.csv, validated on MPC_logger_{6,hor73,longtime2}.csv
# (0.5 s prediction RMSE 0.051 rad against 0.55 rad for the nominal arm). Regenerate with
# scripts/identify_sopra.sh. SI units. The robustness figure uses it as "the real arm": a plant
# the nominal model (config/arms/sopra_mirrored.yaml, chamber order corrected) is far from.
# arm parameters written by softmpc (SI units)
name: sopra
gravity_mps2: 9.8100000000000005
p_max_pa: 65000
valves:
  tau_s: [0.049227179322553861, 0.048067806667244008, 0.048412081931025031, 0.048061379210523274, 0.041390314130515971, 0.051994574849766079]
  dead_time_s: [0.048446024188354898, 0.055838553749985906, 0.03851919706795047, 0.05298433671648467, 0.04403367619782142, 0.049418434432748536]
segments:
  - length_m: 0.125
    sections: 1
    mass_kg: 0.16
    diameter_base_m: 0.035000000000000003
    diameter_top_m: 0.028000000000000001
    stiffness_nm_per_rad: 0.39976104998301776
    damping_nms_per_rad: 0.032765403171194682
    actuation_gain_nm_per_pa: 7.0933114865962374e-06
    connector: {length_m: 0.02, mass_kg: 0.02}
    chamber_directions: [[0.99722737074188073, -0.64781676543955435, -0.38984834945724234], [-0.074414857677991136, -0.76179619217703698, 0.92087907155362347]]
  - length_m: 0.125
    sections: 1
    mass_kg: 0.082000000000000003
    diameter_base_m: 0.028000000000000001
    diameter_top_m: 0.019800000000000002
    stiffness_nm_per_rad: 0.038753003826487005
    damping_nms_per_rad: 0.024261073529826798
    actuation_gain_nm_per_pa: 1.223055041359308e-06
    connector: {length_m: 0.02, mass_kg: 0.023}
    chamber_directions: [[0.99975095335292608, -0.54907544640944927, -0.46073615219568315], [-0.022316614212630391, -0.8357727885916505, 0.88753715305891057]]
