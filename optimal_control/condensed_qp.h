// The stage-wise QP of riccati_qp.h condensed to a dense QP in the inputs and solved by a dual
// active-set method (Goldfarb–Idnani), for short horizons where dense linear algebra on the
// condensed problem beats the interior point's N Riccati recursions.
//
// Condensing. The states are eliminated with the dynamics: with v = [x_0,free; u_0; …; u_N; ξ]
// (the components of x_0 that are not fixed by x_lo,0 = x_hi,0, every input, one slack per soft
// general row), every state is affine in v,
//   x_k = Φ_k v + c_k,   Φ_0 = [I_free 0], c_0 = fixed values of x_0,
//   Φ_{k+1} = A_k Φ_k + B_k E_k,   c_{k+1} = A_k c_k + b_k        (E_k selects u_k),
// and the QP becomes
//   min ½ vᵀ H v + gᵀ v   s.t.  lo ≤ G v ≤ hi (general rows),  v_lo ≤ v ≤ v_hi (simple bounds),
// H = Σ_k [Φ_k; E_k]ᵀ [Q_k S_kᵀ; S_k R_k] [Φ_k; E_k] + diag(Z) on ξ, g likewise from q, r, z.
// The rows of G are the bounds of x_k, k ≥ 1 (Φ_k's rows) and the general rows C_k x_k + D_k u_k
// (C_k Φ_k + D_k E_k, with +ξ on both sides of a soft row: lo − ξ ≤ a ≤ hi + ξ); the simple
// bounds are the inputs' bounds, the free x_0 components' bounds and ξ ≥ 0. A row or bound with
// lo = hi (finite) is an equality with a free multiplier (never two sides); a soft row with
// lo = hi keeps its two sides and its slack.
//
// The active-set method (Goldfarb & Idnani 1983, "A numerically stable dual method for solving
// strictly convex quadratic programs"): H = L Lᵀ; it keeps J = L⁻ᵀ Q and upper triangular R with
// Jᵀ N_A = [R; 0] for the normals N_A of the working set, updated by Givens rotations when a
// constraint is added or dropped. Every iterate is the minimiser on its working set with dual
// multipliers ≥ 0 (dual feasible); the most violated constraint is added, with partial steps
// dropping the working-set constraints whose multiplier would turn negative, until no constraint
// is violated by more than feasibility_tolerance · max(1, |bound|). A violated constraint whose
// normal lies in the span of the working set and that no multiplier can make room for proves
// the hard constraints infeasible (kInfeasible). The first working set is the equalities plus,
// with warm_start, the previous solve's active inequalities (when the condensed dimensions are
// the same), those with a negative multiplier in the equality QP on it dropped one by one.
//
// The condensed Hessian must be positive definite: a soft row with Z = 0 gets
// soft_regularization on its ξ, and a Hessian that is not (numerically) definite is factored
// with regularization · max(1, max |H_ii|) added to its diagonal (else kNumericalFailure).
//
// The result fills the RiccatiQpSolution contract: x, u (the states re-simulated from u and x_0),
// π from the states' stationarity (backward: π_{k−1} = Q_k x_k + S_kᵀ u_k + q_k + A_kᵀ π_k −
// λ_x,k − C_kᵀ λ_g,k, λ net of the sides), every side's multiplier, ξ, the objective and the
// residuals of riccati_qp.h (μ = sᵀλ / m with s the sides' values). `iterations` is 1 (the
// equality QP on the first working set) plus the working-set changes. All workspace is sized by Setup for the QP's sizes and its pattern (which x_0
// components are fixed and which rows soft); Solve does not allocate after the first call with
// the same sizes and pattern.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "optimal_control/riccati_qp.h"

namespace softmpc {

struct CondensedQpOptions {
  /// Working-set changes (adds and drops) per Solve; kIterationLimit after, with the iterate
  /// (dual feasible, primal possibly infeasible).
  int max_iterations = 500;
  /// A constraint counts as violated beyond this · max(1, |bound|) (units of the row).
  double feasibility_tolerance = 1e-10;
  /// Start from the previous solve's active inequalities when the condensed sizes are the same.
  bool warm_start = true;
  /// Added to H's diagonal (· max(1, max |H_ii|)) when H is not numerically positive definite.
  double regularization = 1e-12;
  /// The ξ curvature of a soft row with Z = 0 (a purely linear penalty).
  double soft_regularization = 1e-10;
  bool IsValid(std::string* why) const;
};

class CondensedQpSolver {
 public:
  explicit CondensedQpSolver(const CondensedQpOptions& options = {});
  ~CondensedQpSolver();
  CondensedQpSolver(CondensedQpSolver&&) noexcept;
  CondensedQpSolver& operator=(CondensedQpSolver&&) noexcept;

  /// Sizes the workspace and the solution for qp's sizes and pattern (Solve calls it when they
  /// change).
  void Setup(const StageQp& qp, RiccatiQpSolution* solution);
  /// Solves qp (the solution's x, u on entry are not used: the method starts from the
  /// unconstrained minimum on its first working set). Never throws for numerical outcomes.
  QpStatus Solve(const StageQp& qp, RiccatiQpSolution* solution);
  /// Forget the previous working set (the next Solve starts from the equalities alone).
  void ResetWarmStart();
  /// Condensed sizes of the last Solve: variables, general rows, active constraints at the end.
  int num_variables() const;
  int num_rows() const;
  int num_active() const;
  const CondensedQpOptions& options() const { return options_; }
  CondensedQpOptions& mutable_options() { return options_; }

 private:
  struct Workspace;
  CondensedQpOptions options_;
  std::unique_ptr<Workspace> ws_;
};

}  // namespace softmpc
