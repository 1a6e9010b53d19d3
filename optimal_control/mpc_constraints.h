// The linear constraints of the robust MPC (paper eqs. MPC_dyn, MPC_pressure, MPC_terminal,
// MPC_initial) written into an Ocp.
//
// Rows of Ocp::constraints, in this order:
//   [0, N·nx)                 dynamics x_{k+1} − A_d x_k − B_d u_{k−m} − B_1 u_{k−m−1} = w_d,
//                             k = 0..N−1, with an input delay of m whole steps (0 by default) and
//                             B_1 = 0 unless a fractional delay is modelled; inputs with a negative
//                             index are commands already applied and move to the right-hand side
//   then n_rate·nu            rate limits −Δu_max ≤ u_k − u_{k−1} ≤ Δu_max, k = 1..n_rate:
//                             n_rate = N−1 (rate_steps "all") or min(N−1, num_pressure_steps)
//                             ("pressure_steps": the lab's code, which limits u_{k+1} − u_k only
//                             for the k it boxes)
//   then 6·nseg per step      hexagon H u_k ≤ h for k < num_pressure_steps (hexagon mode)
//   then rows(A_I) per step   soft_mpc: the joint set A_I q_k ≤ b_I as soft rows (slack cost
//                             E ξ² + ρ ξ), k = 0..N−1 and k = N when terminal (SetJointSet)
// Bounds on z:
//   x_0 ∈ x_meas ± initial box (q, q̇ and, with pressure states, the pseudo-pressure states)
//   u_0 ∈ u_prev ± Δu_max; box mode: u_k ∈ [−box, box] for k < num_pressure_steps
//   q̇_N = 0 (terminal_zero_velocity)
#pragma once

#include <Eigen/Core>
#include <string>

#include "model/arm_model.h"
#include "model/linear_model.h"
#include "optimal_control/ocp.h"

namespace softmpc {

struct MpcConstraintOptions {
  double du_max_pa = 10000.0;             ///< |Δu| per entry per control step (Pa)
  std::string pressure_limits = "hexagon"; ///< "hexagon" (exact chamber limits) or "box"
  double pressure_box_pa = 50000.0;       ///< |u| bound in box mode (Pa)
  std::string pressure_steps = "quarter"; ///< "quarter": k < ⌈N/4⌉ (paper); "quarter_floor":
                                          ///< k < max(1, ⌊N/4⌋) (the lab's integer division); "all"
  std::string rate_steps = "all";         ///< Δu rows: "all" k = 1..N−1; "pressure_steps": only
                                          ///< k = 1..num_pressure_steps (the lab's code)
  /// The command u_0's Δu bound is taken from: "applied", the last command sent; "nominal", the
  /// last plan's first input, the tube correction added after the bound (the lab's robust MPC:
  /// its u_prev is the nominal input, its applied command nominal + correction). Set by the
  /// controller through Build's rate_reference.
  std::string rate_from = "applied";
  /// How the command sent is brought inside the chamber limits (controllers/command_limiter.h):
  /// "line", back along the line from the last command; "radial", each segment's pseudo-pressure
  /// scaled towards 0, as the lab's pseudo2real clamped its norm.
  std::string saturation = "line";
  bool terminal_zero_velocity = true;     ///< q̇_N = 0
  Eigen::VectorXd initial_box_q;          ///< |q_0 − q_meas| ≤ (rad, nq; empty = lab default)
  Eigen::VectorXd initial_box_dq;         ///< |q̇_0 − q̇_meas| ≤ (rad/s, nq)
  double initial_box_pressure_pa = 2000;  ///< |p_0 − p_meas| ≤ (pressure states only)
  bool IsValid(int nq, std::string* why) const;
};

class MpcConstraintBuilder {
 public:
  MpcConstraintBuilder(const ArmModel& model, const OcpDims& dims, const MpcConstraintOptions& options);
  /// Writes bounds and rows for the linear model at x_meas with previous command u_prev (the
  /// Δu bound on u_0 around *rate_reference instead when given: rate_from nominal).
  /// B_1 (nx × nu) may be empty: no fractional-delay term. `past` (nu × ≥ m+1): column j is the
  /// command applied j+1 steps ago (column 0 = u_prev); may be empty when delay_steps = 0.
  void Build(const LinearModel& lm, const Eigen::Ref<const Eigen::VectorXd>& x_meas,
             const Eigen::Ref<const Eigen::VectorXd>& u_prev, Ocp* ocp,
             const Eigen::MatrixXd& B1 = Eigen::MatrixXd(), int delay_steps = 0,
             const Eigen::MatrixXd& past = Eigen::MatrixXd(),
             const Eigen::VectorXd* rate_reference = nullptr) const;
  /// soft_mpc (the paper's soft-constrained MPC): rows A q_k ≤ b + ε_k, ε_k ≥ 0 at the cost
  /// εᵀE ε + ρ ‖ε‖₁, E = quadratic_weight·I and ρ = linear_weight, at k < N and also k = N when terminal.
  /// A with 0 rows: none.
  void SetJointSet(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double quadratic_weight,
                   double linear_weight, bool terminal);
  int num_pressure_steps() const { return num_pressure_steps_; }
  /// Rate rows u_k − u_{k−1}, k = 1..num_rate_steps (u_0 − u_prev is a bound, always there).
  int num_rate_steps() const { return num_rate_steps_; }
  const Eigen::MatrixXd& hexagon_H() const { return H_; }
  const Eigen::VectorXd& hexagon_h() const { return h_; }
  const MpcConstraintOptions& options() const { return options_; }

 private:
  OcpDims dims_;
  MpcConstraintOptions options_;
  int num_pressure_steps_ = 0;
  int num_rate_steps_ = 0;
  bool hexagon_ = true;
  Eigen::MatrixXd H_;
  Eigen::VectorXd h_;
  Eigen::MatrixXd set_A_;
  Eigen::VectorXd set_b_;
  double set_quadratic_ = 0, set_linear_ = 0;
  bool set_terminal_ = false;
};

}  // namespace softmpc
