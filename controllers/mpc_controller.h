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
// (A_d, B_d), constraints (optimal_control/mpc_constraints.h), warm start from the previous plan
// shifted by one step, solve; applied u = u_0 + sat(K (x_meas − x_0)), then CommandLimiter. A
// failed or capped solve, a non-finite or stale observation, or a non-finite model falls back to
// the next input of the last accepted plan ("plan") or the previous command ("hold"), counted in
// the stats.
//
// With rti and solver.split (real-time iteration's preparation/feedback phases), the caller calls
// Prepare(next preview) between steps: the model is then linearised at the state the accepted
// plan predicts for the next step, the tube gain found for it, and the first rti_iterations − 1
// QPs solved on the problem predicted with that state; Compute takes the measurement (and the
// estimator's correction) and solves one QP from there. Without a Prepare (or after a fallback)
// Compute does the whole step as above; and so it does, at its measurement, when that is farther
// from the prediction than solver.split_max_q_rad / split_max_dq_radps (a disturbance, a fault).
#pragma once

#include <yaml-cpp/yaml.h>

#include <memory>
#include <string>
#include <vector>

#include "controllers/command_limiter.h"
#include "controllers/controller.h"
#include "controllers/reference_detour.h"
#include "controllers/disturbance_estimator.h"
#include "controllers/ik.h"
#include "controllers/joint_set.h"
#include "controllers/mpc_options.h"
#include "controllers/tube_stability.h"
#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/linear_model.h"
#include "optimal_control/dare.h"
#include "optimal_control/ipopt_solver.h"
#include "optimal_control/mpc_constraints.h"
#include "optimal_control/ocp.h"
#include "optimal_control/ocp_terms.h"
#include "optimal_control/sqp_solver.h"

namespace softmpc {

class MpcController : public Controller {
 public:
  MpcController(const ArmModel& model, const MpcOptions& options);
  ~MpcController() override;

  void Reset(const Observation& first) override;
  const Command& Compute(const Observation& now, const ReferencePreview& ref) override;
  /// solver.split (rti): the next step's model, tube gain and all but its last QP, on the
  /// problem the plan predicts; the next Compute is then the feedback phase, one QP.
  void Prepare(const ReferencePreview& next) override;
  const ControllerStats& stats() const override { return stats_; }
  double period() const override { return options_.period_s; }
  int horizon() const override { return options_.horizon; }
  /// The variant its options make (MpcVariantOf), whatever type they started from.
  std::string name() const override { return MpcVariantOf(options_); }
  std::string solver() const override { return solver_->name(); }

  const MpcOptions& options() const { return options_; }
  /// Replaces the back-end (e.g. a failing one in tests).
  void set_solver(std::unique_ptr<OcpSolver> solver);
  /// Obstacle centres (obstacle_mpc); replaces those of the options. soft_mpc: recomputes the
  /// joint set for spheres of radius obstacles.radius (radii dropped unless sizes match).
  void set_obstacles(const std::vector<Eigen::Vector3d>& centers);
  /// soft_mpc: recomputes the joint set for these obstacles, any solid of model/obstacle.h
  /// (FindJointSet). Throws std::invalid_argument if the start configuration collides (no set).
  void set_obstacle_solids(const std::vector<Obstacle>& obstacles);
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
  // The steps of Compute, in order.
  bool UpdateModelAt(const Eigen::Ref<const Eigen::VectorXd>& q,
                     const Eigen::Ref<const Eigen::VectorXd>& dq);
  void Measure(const Observation& now);
  void HoldDisturbance(bool update);
  bool SetReference(const Observation& now, const ReferencePreview& ref);
  void UpdateTubeGain();
  bool NearPrediction(const Observation& now) const;
  bool SolvePlan(bool prepared, bool warm_shifted, SolveStatus& status, SolveStatus* fallback);
  void ApplyPlan(SolveStatus status);
  void Fallback(SolveStatus status);
  void Finish(const Eigen::VectorXd& candidate);
  void WarmStart();
  /// Time update of the disturbance estimator with the command just sent (model_ok: this
  /// step's linear model is valid; else the estimator skips a step).
  void PredictDisturbance(bool model_ok);
  /// Measurement update (after the deferred time update with measured pressures).
  void UpdateDisturbance();

  ArmModel model_;
  MpcOptions options_;
  ArmData data_;
  LinearModelWorkspace lin_ws_;
  LinearModel lm_, lm_a_, lm_b_;
  OcpDims dims_;
  std::unique_ptr<Ocp> ocp_;
  std::unique_ptr<MpcConstraintBuilder> constraints_;
  std::unique_ptr<OcpSolver> solver_;
  SqpSolver* sqp_ = nullptr;  ///< solver_ if it is the structured back-end
  bool prepared_ = false;     ///< Prepare built this step's model, gain and warm start
  bool can_prepare_ = false;  ///< the last Compute accepted a plan that Prepare may extend
  Eigen::VectorXd x_pred_;    ///< x_1 of that plan: the state Prepare linearises at
  Observation prepare_observation_;
  CommandLimiter limiter_;
  DareSolver dare_;
  DareResult dare_result_;
  TipTrackingTerm* tip_term_ = nullptr;
  JointTrackingTerm* joint_term_ = nullptr;
  ObstacleTerm* obstacle_term_ = nullptr;
  InitialStateTerm* initial_term_ = nullptr;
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
  std::vector<DetourSphere> detour_spheres_;  ///< obstacle_mpc's inflated spheres (empty: none)
  ReferencePreview detoured_ref_;

  Eigen::VectorXd wd_offset_, input_term_;
  Eigen::VectorXd constraint_values_;  ///< g(z) of the solution, for the active-set count
  bool measured_input_ = false, have_prev_model_ = false, u_meas_valid_ = false;
  Eigen::MatrixXd prev_Ad_, prev_Bd_, prev_Ed_;
  Eigen::VectorXd prev_wd_, prev_u_meas_, u_meas_, u_avg_, p_meas_;

  Eigen::MatrixXd K_, P_, Qk_, Rk_, B1_, Bsum_;
  LinearModel lm_c_;
  Eigen::VectorXd x_meas_, u_prev_, u_cand_, u_nominal_, dx_, q_ik_;
  // What u_0's Δu bound is taken from: u_prev_, or with constraints.rate_from nominal the last
  // plan's nominal first input (the command sent after a fallback).
  Eigen::VectorXd u_rate_;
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
