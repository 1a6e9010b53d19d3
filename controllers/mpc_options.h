// Options of the MPC family (mpc_controller.h) and their YAML loader: one registry of the
// variants (MpcVariants), the defaults each variant starts from, and the strict reader of a
// controller file. SI units; every key is documented in config/controllers/*.yaml.
#pragma once

#include <yaml-cpp/yaml.h>

#include <memory>
#include <string>
#include <vector>

#include "controllers/disturbance_estimator.h"
#include "controllers/ik.h"
#include "controllers/joint_set.h"
#include "controllers/tube_stability.h"
#include "model/arm_model.h"
#include "model/residual_model.h"
#include "optimal_control/dare.h"
#include "optimal_control/ipopt_solver.h"
#include "optimal_control/mpc_constraints.h"
#include "optimal_control/sqp_solver.h"

namespace softmpc {

/// One MPC variant: its type name and what it adds to the common OCP.
struct MpcVariant {
  const char* type;
  const char* summary;
};
/// The variants, in the order the documentation lists them.
const std::vector<MpcVariant>& MpcVariants();
/// Is `type` one of MpcVariants()?
bool IsMpcType(const std::string& type);

struct MpcWeights {
  double tip = 500.0;            ///< Q = tip·I₃ (1/m²), k < N
  double tip_terminal = 500.0;   ///< Q_N (1/m²)
  double joint = 50.0;           ///< joint_mpc: W = joint·I (1/rad²), k < N
  double joint_terminal = 50.0;  ///< joint_mpc: W_N
  double dq = 1e-4;              ///< S = dq·I (s²/rad²)
  double u = 1e-12;              ///< R = u·I (1/Pa²)
  double du = 3e-11;             ///< R_Δ = du·I (1/Pa²)
  double initial_q = 1e4;        ///< (q_0 − q_meas) weight (1/rad²); 0: none (paper)
  double initial_dq = 0.01;      ///< (q̇_0 − q̇_meas) weight (s²/rad²); small keeps the tube's
                                 ///< robustness to unmodelled valve lag (pressure_mpc: 1)
  double initial_pressure = 1e-8;  ///< pressure states' initial deviation weight (1/Pa²)
};

struct TubeOptions {
  bool enabled = true;
  double weight_q = 1.0;           ///< DARE state weight on q (1/rad²)
  double weight_dq = 1e-2;         ///< on q̇ (s²/rad²)
  double weight_pressure = 1e-10;  ///< on pressure states (1/Pa²)
  double weight_u = 1e-10;         ///< DARE input weight (1/Pa²)
  double max_correction_pa = 5000; ///< |K (x_meas − x_0)| per entry ≤ this (Pa)
  DareOptions dare;
  /// Without pressure states (robust_mpc): K is scaled by the largest α ≤ 1 that keeps the loop
  /// stable with the arm file's valves times each of lag_check.scales (tube_stability.h).
  /// Disabled: the paper's K from the DARE as it is.
  TubeLagCheckOptions lag_check;
};

struct ObstacleOptions {
  double weight = 1.0;                     ///< L (cost units); 1 with the detour (the paper's 5 without)
  double sharpness = 2500.0;               ///< l (1/m²): exp(−1) at 2 cm
  bool terminal = false;                   ///< also penalise at k = N
  std::vector<Eigen::Vector3d> centers;    ///< o_i (world, m)
  double radius = 0.03;                    ///< sphere radius of every o_i (m) ...
  std::vector<double> radii;               ///< ... unless given per centre (m)
  /// obstacle_mpc: preview points inside a sphere inflated by the tip's radius and this margin
  /// are moved onto it (controllers/reference_detour.h); off: the paper's penalty alone.
  bool detour = true;
  double detour_margin_m = 0.01;
};

/// soft_mpc: the joint set's soft rows A_I q_k ≤ b_I + ε_k (MpcConstraintBuilder::SetJointSet)
/// and the offline set finder (FindJointSet), run at construction and on set_obstacles, on the
/// spheres (obstacles.centers, radius/radii).
struct SoftConstraintOptions {
  double quadratic_weight = 1e4;   ///< E (1/rad²), the paper's εᵀEε
  double linear_weight = 100.0;    ///< ρ (1/rad), the exact L1 slack weight ρ‖ε‖₁
  bool terminal = true;            ///< also at k = N
  Eigen::VectorXd start_q;         ///< configuration the set must contain (rad); empty: q = 0
  std::vector<Eigen::Vector3d> targets;  ///< task-space targets for check_inclusion (m)
  JointSetOptions finder;
};

struct MpcOptions {
  /// robust_mpc | pressure_mpc | obstacle_mpc | joint_mpc | soft_mpc: the type whose defaults
  /// these are (DefaultMpcOptions); the loader sets it to MpcVariantOf once the flags are read.
  std::string type = "robust_mpc";
  double period_s = 1.0 / 15.0;
  int horizon = 7;
  MpcWeights weights;
  MpcConstraintOptions constraints;
  TubeOptions tube;
  bool pressure_states = false;     ///< pressure_mpc
  double pressure_tau_s = 0.06;     ///< lag of the pseudo-pressure states (s)
  /// Linearise gravity too: A_c gains −B⁻¹ ∂g/∂q in the q̈ rows (∂g/∂q by central differences,
  /// step gravity_fd_step_rad) and w the matching offset, so the prediction is the first-order
  /// Taylor model at the measured state. false: the paper's A_c with g frozen at the measured q.
  bool linearize_gravity = true;
  double gravity_fd_step_rad = 1e-6;
  /// The prediction's affine term w = −B⁻¹(c + g) (false: w = 0, as the lab's robust MPC code ran,
  /// its affine term never filled in: the figure sim_to_real's lab controller).
  bool affine_term = true;
  /// The prediction model's actuation gains times this (1: the arm as given). 0.01 is the lab's
  /// robust MPC code: its inputs in mbar went into an actuation matrix in N m per Pa, so it
  /// predicted a hundredth of the moment every pressure makes (the figure sim_to_real's lab
  /// controller). The commands, limits and the plant are untouched.
  double model_actuation_scale = 1.0;
  /// `model: {residual: FILE}`: a learned residual generalised force r(q, q̇, u)
  /// (model/residual_model.h, `softmpc identify --fit residual`) added to the prediction model's
  /// equation of motion and linearised with the rest at each step (about the measured state and
  /// the last command). Empty / null: none, the prediction model as without the key.
  std::string residual_file;
  std::shared_ptr<const ResidualModel> residual;
  /// Input dead time d (s, 0 ≤ d < horizon·period): the command reaches the plant d after it
  /// is sent. With d = m·T + r, over step k the input is u_{k−m−1} for r, then u_{k−m} (exact
  /// ZOH of both pieces); commands already sent enter the prediction as known inputs.
  double input_delay_s = 0;
  bool obstacle_penalty = false;    ///< obstacle_mpc
  ObstacleOptions obstacles;
  bool joint_set_slack = false;     ///< soft_mpc
  SoftConstraintOptions soft;       ///< soft_mpc
  bool joint_space = false;         ///< joint_mpc
  IkOptions ik;                     ///< joint_mpc
  /// The back-end: "ipopt" (the NLP by Ipopt), "rti" (one structured QP per step,
  /// optimal_control/sqp_solver.h) or "sqp" (structured QPs to convergence).
  std::string solver_type = "rti";
  IpoptOptions solver;              ///< solver_type ipopt
  /// Each step's starting point: "shifted" (the last plan moved one step on, its multipliers
  /// too), "cold" (states at the measurement, inputs at the last command, no multipliers) or
  /// "zero_input" (states at the measurement, inputs 0: the lab's code, whose inputs CasADi
  /// starts at 0 every solve).
  std::string initial_guess = "shifted";
  SqpOptions sqp;                   ///< solver_type rti / sqp (the controller sets sqp.type to it)
  /// Offset-free MPC: a constant generalized-force disturbance estimated with the state
  /// (disturbance_estimator.h) and held over the horizon. Disabled: the paper's formulation.
  DisturbanceOptions disturbance;
  std::string fallback = "plan";    ///< "plan" (last accepted plan's next input) or "hold"
  /// Every solution (also one reported solved) must satisfy its constraints to this tolerance
  /// (Ocp::MaxViolation, relative to max(1, |bound|)); otherwise the step falls back.
  double feasibility_tolerance = 1e-6;
  /// Use an iteration- or time-capped iterate if it satisfies every constraint to this
  /// tolerance (Ocp::MaxViolation, relative to max(1, |bound|); ≤ 0: never use capped iterates).
  double capped_feasibility_tolerance = 1e-6;
  bool IsValid(const ArmModel& model, std::string* why) const;
};

/// The variant the options describe, from their flags: the obstacle penalty → obstacle_mpc, the
/// joint set → soft_mpc, joint space → joint_mpc (each with or without pressure states), else
/// pressure states → pressure_mpc, none → robust_mpc. What a controller reports itself as: a
/// robust_mpc whose YAML enables the obstacle penalty is an obstacle_mpc.
std::string MpcVariantOf(const MpcOptions& options);

/// The in-class defaults adjusted for a controller type (which variant flags are on), with
/// the lab's initial boxes for the model's nq. Throws std::invalid_argument for an unknown type.
MpcOptions DefaultMpcOptions(const std::string& type, const ArmModel& model);
/// What `input_delay_s: valves` stands for: the arm file's valve dead time δ (mean over the
/// chambers), plus their lag τ when the prediction has no pressure states. A first-order lag
/// behind a dead time, e^{−δs}/(τs + 1), delays a signal by δ + τ on average (the mean of its
/// impulse response), so a prediction without the lag sees the command arrive when most of it
/// has: the usual first-order-plus-dead-time reduction to a dead time.
double ValveInputDelay(const ArmModel& model, bool pressure_states);
/// What `pressure_states.tau_s: valves` stands for: the arm file's valve lag (mean over the
/// chambers).
double ValveLag(const ArmModel& model);
/// Defaults for `type`, then every key of `node` (strict: unknown keys, wrong types and invalid
/// values throw ConfigError naming `source`).
MpcOptions LoadMpcOptions(const std::string& type, const ArmModel& model, const YAML::Node& node,
                          const std::string& source);

}  // namespace softmpc
