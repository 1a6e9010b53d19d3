// A stage-wise convex QP and its primal-dual interior-point solver with a Riccati recursion
// (HPIPM-style structure exploitation, written here):
//
//   min  Σ_{k=0..N} ½ [x_k; u_k]ᵀ [Q_k S_kᵀ; S_k R_k] [x_k; u_k] + q_kᵀ x_k + r_kᵀ u_k
//                   + Σ_i soft_i(ξ_k,i)
//   s.t. x_{k+1} = A_k x_k + B_k u_k + b_k                    k = 0..N−1
//        x_lo,k ≤ x_k ≤ x_hi,k,  u_lo,k ≤ u_k ≤ u_hi,k         (±∞: no bound, lo = hi: fixed)
//        g_lo,k − ξ_k ≤ C_k x_k + D_k u_k ≤ g_hi,k + ξ_k,  ξ_k ≥ 0
//
// Stage sizes may differ (nx_k, nu_k, ng_k; nu_N is normally 0). A general row i of stage k is
// soft when soft_quadratic_k[i] > 0 or soft_linear_k[i] > 0: its violation ξ costs
// ½ Z ξ² + z ξ (one slack for both sides); otherwise ξ = 0 (hard). x_0 is a decision variable
// like any other (fix it with x_lo,0 = x_hi,0).
//
// The solver: Mehrotra predictor–corrector on the inequality slacks, each Newton system solved
// by a backward Riccati recursion over the stages (O(N (nx + nu)³)), the barrier and slack terms
// condensed into the stage Hessians. All workspace is sized by Setup(); Solve() does not
// allocate afterwards as long as the dimensions stay those of Setup(). An optional active-set
// polish (RiccatiQpOptions::polish) removes the IPM's O(μ) error at the end.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace softmpc {

struct StageQp {
  int horizon = 0;                   ///< N ≥ 1
  std::vector<int> nx, nu, ng;       ///< per stage k = 0..N
  std::vector<Eigen::MatrixXd> A, B; ///< k = 0..N−1: A_k (nx_{k+1} × nx_k), B_k (nx_{k+1} × nu_k)
  std::vector<Eigen::VectorXd> b;    ///< k = 0..N−1 (nx_{k+1})
  std::vector<Eigen::MatrixXd> Q, R, S;  ///< k = 0..N: Q (nx×nx), R (nu×nu), S (nu×nx)
  std::vector<Eigen::VectorXd> q, r;
  std::vector<Eigen::VectorXd> x_lo, x_hi, u_lo, u_hi;
  std::vector<Eigen::MatrixXd> C, D;     ///< ng × nx, ng × nu
  std::vector<Eigen::VectorXd> g_lo, g_hi;
  std::vector<Eigen::VectorXd> soft_quadratic, soft_linear;  ///< ng each; 0 and 0: hard row

  /// Sizes every member for these stage sizes (nx, nu, ng of length N+1) and zeroes it; bounds
  /// become ±∞ and rows hard.
  void Resize(const std::vector<int>& nx, const std::vector<int>& nu, const std::vector<int>& ng);
  /// Total number of primal variables Σ (nx_k + nu_k).
  int num_primal() const;
};

enum class QpStatus {
  kSolved,             ///< residuals and duality measure below tolerance
  kIterationLimit,     ///< max_iterations reached first (the last iterate is returned)
  kInfeasible,         ///< the hard constraints look infeasible (diverging duals / stalled primal)
  kNumericalFailure,   ///< a non-finite number or a Riccati factorisation that failed
  /// The factorisation lost definiteness near the solution (barrier terms of active sides, e.g.
  /// both sides of an equality, reach 1e13 and the recursion's rounding exceeds the reduced
  /// Hessian) at an iterate whose residuals and μ are within acceptable_tolerance.
  kAcceptable,
};
const char* ToString(QpStatus status);

struct RiccatiQpOptions {
  int max_iterations = 50;
  double tolerance = 1e-9;        ///< on the scaled residual norms and on the duality measure μ
  double regularization = 1e-12;  ///< added to the reduced input Hessian's diagonal if needed
  /// A factorisation failure at an iterate within this (same scaling as tolerance; at least
  /// tolerance) ends in kAcceptable instead of kNumericalFailure. The MPC checks the iterate's
  /// constraint violation before using it.
  double acceptable_tolerance = 1e-3;
  /// Start from the given primal iterate (x, u of the solution) instead of the origin; slacks
  /// and multipliers are always re-initialised (interior-point warm starts do not pay).
  bool warm_start = true;
  /// How a warm-started Solve (warm_start with a finite primal guess of the right sizes)
  /// initialises the slacks and multipliers. kCold: as a cold start, s = max(c, 1), λ = 1,
  /// ξ = λ_ξ = 1 (the rule before issue 29's fourth round, kept to time both in one run).
  /// kSmallMu: s = max(c, warm_slack_min) (the guess pushed inside by that margin),
  /// λ = warm_mu0 / s, soft ξ = max(violation, warm_slack_min) and λ_ξ = warm_mu0 / ξ, so the
  /// IPM starts at μ = warm_mu0 near the shifted previous solution. That start can stall (a
  /// guess far from the solution with a small μ: steps of 10⁻³–10⁻² while the residuals stay
  /// put): when one of its first warm_probe_iterations steps is shorter than warm_min_step, or
  /// it is not kSolved within warm_max_iterations (or ends in any other status), the same Solve
  /// restarts from the kCold point with the full max_iterations; the iterations of both count.
  /// A cold start (no guess) always uses the kCold point.
  enum class InitialPoint { kCold, kSmallMu };
  InitialPoint warm_initial_point = InitialPoint::kSmallMu;
  double warm_mu0 = 1e-3;
  double warm_slack_min = 1e-2;
  int warm_max_iterations = 12;
  int warm_probe_iterations = 2;
  double warm_min_step = 0.1;
  /// In the kSmallMu attempt, the fraction of the distance to the boundary (s, λ, ξ > 0) that
  /// a step may cover is τ = max(0.995, 1 − μ / scale) (scale: the gradients' size, as in the
  /// tolerance on μ) instead of 0.995, as Ipopt's τ = max(τ_min, 1 − μ): from a start near the
  /// solution an inactive side's λ goes to ~0 in one step, so a fixed τ = 0.995 caps μ's
  /// decrease at ~200× per iteration. A failure of that attempt restarts from the kCold point
  /// (with τ = 0.995) as any other. false: 0.995 (the rule of issue 29's fourth round).
  bool warm_adaptive_boundary = true;
  /// The restart from the kCold point after a failed kSmallMu attempt. false only to show what
  /// the restart is for (the attempt's own status and iterate are then returned).
  bool warm_fallback = true;
  /// After kSolved, guess the active set from the final iterate (a side is active when its
  /// multiplier exceeds its slack, lo = hi sides always; a soft row keeps its slack ξ as a free
  /// variable when ξ > λ_ξ, else ξ = 0) and solve that equality-constrained QP (one more
  /// Riccati factorisation with weight 1/δ on the active sides, 0 on the others, plus iterative
  /// refinement on the exact KKT system). The polished point replaces the IPM's only if it is
  /// primal feasible, its active multipliers have the right sign and its objective is not
  /// worse; RiccatiQpSolution::polished tells.
  bool polish = true;
  /// With polish: when the guess has no active side (no λ > s, no lo = hi row: its equality QP
  /// keeps only the dynamics and the fixed components), refine with the IPM's last
  /// factorisation instead of factoring the polish's own system. That factorisation differs
  /// from the polish's only by the inactive sides' barrier terms Σ = λ/s (of order μ), so the
  /// refinement on the exact KKT residuals converges to the same point; the acceptance is the
  /// same. false: always factor (the earlier polish, kept to time both in one run).
  bool polish_reuse_factorization = true;
  /// The stage products of the factorisation by the solver's own small-matrix kernels
  /// (optimal_control/stage_kernels.h); false: Eigen's general products (the earlier kernels,
  /// kept so that both are timed in one benchmark run; the same solution to rounding).
  bool small_kernels = true;
  /// Wall-clock budget of one Solve (s): at the first iteration past it the solve ends with
  /// kIterationLimit and its last iterate (checked once per iteration). ∞: no cap.
  double max_wall_time_s = std::numeric_limits<double>::infinity();
  bool IsValid(std::string* why) const;
};

struct RiccatiQpSolution {
  std::vector<Eigen::VectorXd> x, u;        ///< k = 0..N
  std::vector<Eigen::VectorXd> pi;          ///< dynamics multipliers, k = 0..N−1 (nx_{k+1})
  /// Inequality multipliers ≥ 0 (lower side, upper side) of x bounds, u bounds, general rows.
  std::vector<Eigen::VectorXd> lam_x_lo, lam_x_hi, lam_u_lo, lam_u_hi, lam_g_lo, lam_g_hi;
  std::vector<Eigen::VectorXd> slack;       ///< ξ_k of the general rows (0 for hard rows)
  QpStatus status = QpStatus::kNumericalFailure;
  int iterations = 0;
  double objective = 0;
  /// ∞-norms at the returned iterate: stationarity, dynamics, inequality (violation of the
  /// bounds and rows), and the duality measure μ = sᵀλ / m.
  double res_stationarity = 0, res_equality = 0, res_inequality = 0, mu = 0;
  /// True when the active-set polish (RiccatiQpOptions::polish) was accepted: the point is then
  /// the exact solution of the equality QP on the guessed active set (multipliers of inactive
  /// sides exactly 0), otherwise the IPM's last iterate.
  bool polished = false;
  /// True when the kSmallMu start (RiccatiQpOptions::warm_initial_point) was not solved within
  /// its budget and the Solve restarted from the cold point (iterations counts both).
  bool restarted = false;
};

class RiccatiQpSolver {
 public:
  explicit RiccatiQpSolver(const RiccatiQpOptions& options = {});
  ~RiccatiQpSolver();
  RiccatiQpSolver(RiccatiQpSolver&&) noexcept;
  RiccatiQpSolver& operator=(RiccatiQpSolver&&) noexcept;

  /// Sizes the workspace and the solution for qp's dimensions (called by Solve when they change).
  void Setup(const StageQp& qp, RiccatiQpSolution* solution);
  /// Solves qp. With options.warm_start and a solution of the right sizes, its x, u are the
  /// initial primal guess. Never throws for numerical outcomes (the status says).
  QpStatus Solve(const StageQp& qp, RiccatiQpSolution* solution);
  const RiccatiQpOptions& options() const { return options_; }
  RiccatiQpOptions& mutable_options() { return options_; }

 private:
  struct Workspace;
  RiccatiQpOptions options_;
  std::unique_ptr<Workspace> ws_;
};

}  // namespace softmpc
