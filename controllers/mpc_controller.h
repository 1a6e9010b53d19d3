// The MPC family (paper section "Robust MPC formulation"): one controller class whose OCP is
// composed from terms according to its options, so the variants differ only in data:
//
//   robust_mpc     task-space tracking + q̇, u, Δu regularisation; tube gain from the DARE
//   pressure_mpc   the same with pseudo-pressure states (first-order lag, paper eq. 4states_dyn)
//   obstacle_mpc   robust_mpc + obstacle penalty Σ L·exp(−l‖E(q_k) − o_i‖²)
//   joint_mpc      IK of the reference preview, then joint-space tracking (prior art)
//   soft_mpc       robust_mpc + slack-penalised joint set A_I q_k ≤ b_I + ε_k (paper eq.
//                  soft_MPC), the set found offline from the obstacle spheres (joint_set.h)
//
// Each step: model update at the observed (q, q̇), exact ZOH discretisation, DARE gain K on
// (A_d, B_d), constraints (mpc_constraints.h), warm start from the previous plan shifted by one
// step, solve; applied u = u_0 + sat(K (x_meas − x_0)), then CommandLimiter. A failed or capped
// solve, a non-finite or stale observation, or a non-finite model falls back to the next input of
// the last accepted plan ("plan") or the previous command ("hold"), counted in the stats.
#pragma once

#include <yaml-cpp/yaml.h>

#include <memory>
#include <string>
#include <vector>

#include "controllers/command_limiter.h"
#include "controllers/controller.h"
#include "controllers/dare.h"
#include "controllers/disturbance_estimator.h"
#include "controllers/ik.h"
#include "controllers/ipopt_solver.h"
#include "controllers/joint_set.h"
#include "controllers/mpc_constraints.h"
#include "controllers/ocp.h"
#include "controllers/ocp_terms.h"
#include "controllers/tube_stability.h"
#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/linear_model.h"

namespace softmpc {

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
  double weight = 5.0;                     ///< L (cost units)
  double sharpness = 2500.0;               ///< l (1/m²): exp(−1) at 2 cm
  bool terminal = false;                   ///< also penalise at k = N
  std::vector<Eigen::Vector3d> centers;    ///< o_i (world, m)
  double radius = 0.03;                    ///< soft_mpc: sphere radius of every o_i (m) ...
  std::vector<double> radii;               ///< ... unless given per centre (m)
};

/// soft_mpc: the slack penalty (JointSetTerm) and the offline set finder (FindJointSet) run at
/// construction and on set_obstacles, on the spheres (obstacles.centers, radius/radii).
struct SoftConstraintOptions {
  double quadratic_weight = 1e4;   ///< E (1/rad²), paper's εᵀEε
  double linear_weight = 100.0;    ///< ρ (1/rad), smoothed L1 slack weight
  double smoothing_rad = 0.005;    ///< δ of the Huber smoothing (rad)
  bool terminal = true;            ///< also at k = N
  Eigen::VectorXd start_q;         ///< configuration the set must contain (rad); empty: q = 0
  std::vector<Eigen::Vector3d> targets;  ///< task-space targets for check_inclusion (m)
  JointSetOptions finder;
};

struct MpcOptions {
  std::string type = "robust_mpc";  ///< robust_mpc | pressure_mpc | obstacle_mpc | joint_mpc | soft_mpc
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
  IpoptOptions solver;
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

class MpcController : public Controller {
 public:
  MpcController(const ArmModel& model, const MpcOptions& options);
  ~MpcController() override;

  void Reset(const Observation& first) override;
  const Command& Compute(const Observation& now, const ReferencePreview& ref) override;
  const ControllerStats& stats() const override { return stats_; }
  double period() const override { return options_.period_s; }
  int horizon() const override { return options_.horizon; }
  std::string name() const override { return options_.type; }

  const MpcOptions& options() const { return options_; }
  /// Replaces the back-end (e.g. a failing one in tests).
  void set_solver(std::unique_ptr<OcpSolver> solver) { solver_ = std::move(solver); }
  /// Obstacle centres (obstacle_mpc); replaces those of the options. soft_mpc: recomputes the
  /// joint set for spheres of radius obstacles.radius (radii dropped unless sizes match).
  void set_obstacles(const std::vector<Eigen::Vector3d>& centers);
  /// soft_mpc: recomputes the joint set for these spheres (FindJointSet). Throws
  /// std::invalid_argument if the start configuration collides (no set).
  void set_obstacle_spheres(const std::vector<Sphere>& spheres);
  /// soft_mpc: uses this set (A: rows × nq) instead of the finder's.
  void set_joint_set(const JointSet& set);
  /// soft_mpc: the set in use (empty A otherwise).
  const JointSet& joint_set() const { return joint_set_; }

  // Introspection of the last step (tests, logs).
  const Ocp& ocp() const { return *ocp_; }
  const OcpSolution& solution() const { return solution_; }
  const LinearModel& linear_model() const { return lm_; }
  /// B_1 of the delayed input (empty without input delay).
  const Eigen::MatrixXd& delayed_input_matrix() const { return B1_; }
  const Eigen::MatrixXd& tube_gain() const { return K_; }
  /// The disturbance estimator (nullptr when disturbance.enabled is false).
  const DisturbanceEstimator* disturbance_estimator() const { return disturbance_.get(); }
  /// The last step's prediction model with the disturbance estimate held (A_d, B_d, w_d).
  const LinearModel& prediction_model() const { return lm_ocp_; }
  const DareResult& dare_result() const { return dare_result_; }
  const Eigen::VectorXd& measured_state() const { return x_meas_; }
  /// u_0 of the last accepted plan, before the tube correction and the limiter.
  const Eigen::VectorXd& nominal_input() const { return u_nominal_; }
  const CommandLimiter& limiter() const { return limiter_; }

 private:
  bool ObservationValid(const Observation& now) const;
  void Fallback(SolveStatus status);
  void Finish(const Eigen::VectorXd& candidate);
  void WarmStart();
  /// Time update of the disturbance estimator with the command just sent (model_ok: this
  /// step's linear model is valid; else the estimator skips a step).
  void PredictDisturbance(bool model_ok);
  /// Measurement update (after the deferred time update with measured pressures).
  void UpdateDisturbance();
  /// Ad, Bd, wd over ts at the state of data_, with the gravity term linearised.

  ArmModel model_;
  MpcOptions options_;
  ArmData data_;
  LinearModelWorkspace lin_ws_;
  LinearModel lm_, lm_a_, lm_b_;
  OcpDims dims_;
  std::unique_ptr<Ocp> ocp_;
  std::unique_ptr<MpcConstraintBuilder> constraints_;
  std::unique_ptr<OcpSolver> solver_;
  CommandLimiter limiter_;
  DareSolver dare_;
  DareResult dare_result_;
  TipTrackingTerm* tip_term_ = nullptr;
  JointTrackingTerm* joint_term_ = nullptr;
  ObstacleTerm* obstacle_term_ = nullptr;
  InitialStateTerm* initial_term_ = nullptr;
  JointSetTerm* joint_set_term_ = nullptr;
  JointSet joint_set_;
  std::unique_ptr<DisturbanceEstimator> disturbance_;
  std::unique_ptr<TubeLagCheck> lag_check_;
  double tube_scale_ = 1.0;
  Eigen::MatrixXd Ed_;            ///< E_d over a whole period (with the delay split)
  Eigen::MatrixXd G_, EdA_;       ///< the estimator's θ input matrix; E_d A (pressure states)
  LinearModel lm_ocp_;            ///< the prediction with θ̂ held (what the OCP and DARE use)
  Eigen::MatrixXd B1_ocp_, Bsum_ocp_;
  Eigen::VectorXd gain_diag_;
  bool tip_offset_enabled_ = false, have_tip_offset_ = false;
  double tip_offset_alpha_ = 1;
  Eigen::Vector3d tip_offset_ = Eigen::Vector3d::Zero();
  ArmData tip_data_;
  ReferencePreview shifted_ref_;
  Eigen::VectorXd wd_offset_, input_term_;
  Eigen::VectorXd constraint_values_;  ///< g(z) of the solution, for the active-set count
  bool measured_input_ = false, have_prev_model_ = false, u_meas_valid_ = false;
  Eigen::MatrixXd prev_Ad_, prev_Bd_, prev_Ed_;
  Eigen::VectorXd prev_wd_, prev_u_meas_, u_meas_, u_avg_, p_meas_;

  Eigen::MatrixXd K_, P_, Qk_, Rk_, B1_, Bsum_;
  LinearModel lm_c_;
  Eigen::VectorXd x_meas_, u_prev_, u_cand_, u_nominal_, dx_, q_ik_;
  OcpSolution solution_, warm_;
  bool have_plan_ = false;
  int steps_since_plan_ = 0;
  Eigen::MatrixXd plan_u_;  ///< nu × N of the last accepted plan
  int delay_steps_ = 0;           ///< m of the input delay
  double delay_fraction_s_ = 0;   ///< r of the input delay
  Eigen::MatrixXd past_;          ///< nu × (m+2): commands applied 1..m+2 steps ago
  double last_time_ = 0;
  bool have_time_ = false;
  Command command_;
  ControllerStats stats_;
};

}  // namespace softmpc
