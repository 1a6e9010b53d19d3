# SoPrA as the paper simulated it: config/arms/sopra.yaml with ideal valves and nothing else
# changed (tests/model: Loader.IdealValveArmIsSopraWithIdealValves keeps the two in step). Used
# by the paper figures' ideal-valve plant, for the plant and the controller's model alike.
name: sopra_ideal_valves
gravity_mps2: 9.81
p_max_pa: 65000.0            # chamber pressure limit; chambers work in [0, p_max]
# Ideal valves: the chamber pressure follows the command within 1 ms (the CVODE plant needs a
# lag > 0), no dead time.
valves:
  tau_s: 0.001
  dead_time_s: 0.0
segments:
  - length_m: 0.125
    sections: 1                          # PCC sections this segment is split into
    mass_kg: 0.160
    diameter_base_m: 0.035
    diameter_top_m: 0.028
    stiffness_nm_per_rad: 0.1263         # k_s, whole segment
    damping_nms_per_rad: 0.0217          # d_s, whole segment
    actuation_gain_nm_per_pa: 3.878e-6   # a_s, pseudo-pressure -> moment
    connector: {length_m: 0.020, mass_kg: 0.020}
    # optional: chamber_directions: [[1, -0.5, -0.5], [0, 0.8660254037844386, -0.8660254037844386]]
  - length_m: 0.125
    sections: 1
    mass_kg: 0.082
    diameter_base_m: 0.028
    diameter_top_m: 0.0198
    stiffness_nm_per_rad: 0.0737
    damping_nms_per_rad: 0.0025
    actuation_gain_nm_per_pa: 1.415e-6
    connector: {length_m: 0.020, mass_kg: 0.023}
