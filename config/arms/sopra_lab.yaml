# The nominal arm as the lab's controller saw it: sopra_mirrored.yaml (the nominal parameters of
# sopra.yaml with the real arm's chamber order) with its tip at the end of the last segment, the
# tip connector left out of the kinematics as the lab's code left it out of the tip it tracked and
# logged (data/sopra/README.md); the connector's mass is kept, at the segment's end. The model of
# the lab's MPC in the figure sim_to_real, whose twin measures the same tip
# (measurement.tip_connector: false). SI units throughout: m, kg, s, rad, Pa.
# Segments are listed base first. Every key is required unless marked optional.
name: sopra_lab
gravity_mps2: 9.81
p_max_pa: 65000.0            # chamber pressure limit; chambers work in [0, p_max]
# Valve and tube dynamics per chamber (first-order lag + dead time): the lab's round values, as in
# sopra.yaml. The per-chamber fit on data/sopra/valve_step_log.csv (softmpc identify --fit
# pressure, the values of sopra_identified.yaml) splits the delay differently (lag 0.041-0.052 s,
# dead time 0.039-0.056 s) with the same mean delay. A single value applies to every chamber; a
# list gives one value per chamber (3 per segment, base segment first).
valves:
  tau_s: 0.06
  dead_time_s: 0.04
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
    chamber_directions: [[1, -0.5, -0.5], [0, -0.8660254037844386, 0.8660254037844386]]
  - length_m: 0.125
    sections: 1
    mass_kg: 0.082
    diameter_base_m: 0.028
    diameter_top_m: 0.0198
    stiffness_nm_per_rad: 0.0737
    damping_nms_per_rad: 0.0025
    actuation_gain_nm_per_pa: 1.415e-6
    connector: {length_m: 0.0, mass_kg: 0.023}     # the lab's tip: no connector after it
    chamber_directions: [[1, -0.5, -0.5], [0, -0.8660254037844386, 0.8660254037844386]]
