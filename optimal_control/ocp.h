// An optimal-control problem over a horizon N composed of cost terms (docs/design.md: Crocoddyl /
// OCS2 style) and linear constraints, handed to an OcpSolver back-end.
//
// Decision vector z (dims = OcpDims):
//   z[k·nx, (k+1)·nx)                     x_k, k = 0..N        (state layout of LinearModel)
//   z[(N+1)·nx + k·nu, … + nu)            u_k, k = 0..N−1      (pseudo-pressures, Pa)
//
// A cost term acts on one node k at a time through the node vector
//   w_k = [x_k (nx); u_k (nu); u_{k−1} (nu)]      (size nx + 2·nu)
// At k = N there is no u_N (its entries are 0 and their derivatives are ignored); at k = 0,
// u_{−1} is the previously applied command Ocp::u_prev, a parameter (its derivatives are
// ignored). The total cost is Σ_k Σ_terms term.Evaluate(k, w_k).
//
// Constraints are linear: bounds z_lower ≤ z ≤ z_upper and rows g_lower ≤ G z ≤ g_upper, G given
// as triplets. Equalities have equal bounds; ±kInfinity means no bound. A row may be soft: it
// may be violated by a slack ξ ≥ 0 (g_lower − ξ ≤ G z ≤ g_upper + ξ) at the cost ½ Z ξ² + ζ ξ,
// which every back-end adds to the objective (Ipopt with a slack variable per soft row, the
// structured back-end as a soft row of its QP); SoftPenalty is that cost at the optimal ξ.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "optimal_control/solve_status.h"

namespace softmpc {

inline constexpr double kInfinity = std::numeric_limits<double>::infinity();

struct OcpDims {
  int horizon = 0;  ///< N ≥ 1
  int nx = 0;       ///< state size
  int nu = 0;       ///< input size
  int nq = 0;       ///< x_k[0, nq) is q, x_k[nq, 2nq) is q̇
  int num_vars() const { return (horizon + 1) * nx + horizon * nu; }
  int x_offset(int k) const { return k * nx; }
  int u_offset(int k) const { return (horizon + 1) * nx + k * nu; }
  int node_size() const { return nx + 2 * nu; }
};

enum class HessianKind {
  kExact,        ///< the exact Hessian of the term's value
  kGaussNewton,  ///< JᵀHJ through a map whose second derivative is dropped (exact where the outer
                 ///< gradient vanishes)
};

/// One stage or terminal cost term.
class OcpTerm {
 public:
  virtual ~OcpTerm() = default;
  virtual std::string name() const = 0;
  /// Does the term contribute at node k of horizon N (k = 0..N)?
  virtual bool ActiveAt(int k, int horizon) const = 0;
  virtual HessianKind hessian_kind() const = 0;
  /// Is the term's Hessian positive semi-definite everywhere? Back-ends that need a convex model
  /// (SqpSolver) refuse an Ocp with a non-convex term.
  virtual bool convex() const { return true; }
  /// Asks a non-convex term for a convex (PSD) Hessian model of its own, if it has one (then
  /// convex() returns true). Back-ends that need a convex model call it once (SqpSolver).
  virtual void RequestConvexHessian() {}
  /// Can the term's Hessian couple x_k with u_k or u_{k−1}? A back-end that places a node's
  /// inputs in a later stage than its state (SqpSolver's dead-time shift) needs false from every
  /// term; true, the default, is always safe.
  virtual bool couples_state_and_input() const { return true; }
  /// Called once with the problem dimensions before any Evaluate.
  virtual void Setup(const OcpDims& dims) { dims_ = dims; }
  /// The value at node k for node vector w (layout above). If grad is non-null, adds ∂value/∂w
  /// to it (size node_size); if hess is non-null adds the (symmetric, full) Hessian. No
  /// allocation.
  virtual double Evaluate(int k, const Eigen::Ref<const Eigen::VectorXd>& w, Eigen::VectorXd* grad,
                          Eigen::MatrixXd* hess) = 0;
  /// Work on node k at w that a later Evaluate at the same w may reuse (an MPC's preparation
  /// phase, before the measurement); Evaluate's results must not depend on whether it ran.
  /// Default: nothing.
  virtual void Prepare(int k, const Eigen::Ref<const Eigen::VectorXd>& w) {
    (void)k;
    (void)w;
  }

 protected:
  OcpDims dims_;
};

/// Linear constraint rows lower ≤ G z ≤ upper; the triplet structure stays fixed between
/// control steps (values are updated in place).
struct LinearConstraints {
  std::vector<int> row, col;
  std::vector<double> value;
  Eigen::VectorXd lower, upper;
  /// Per row, the slack cost's quadratic weight Z and linear weight ζ of a soft row (≥ 0; both
  /// 0: a hard row). Empty: every row is hard.
  Eigen::VectorXd soft_quadratic, soft_linear;
  int num_rows() const { return static_cast<int>(lower.size()); }
  int num_nonzeros() const { return static_cast<int>(value.size()); }
  bool soft(int r) const {
    return soft_quadratic.size() == lower.size() && soft_linear.size() == lower.size() &&
           (soft_quadratic[r] > 0 || soft_linear[r] > 0);
  }
};

class Ocp {
 public:
  explicit Ocp(const OcpDims& dims);

  const OcpDims& dims() const { return dims_; }

  /// Adds a term (Setup is called); returns a non-owning pointer for parameter updates.
  template <typename T>
  T* Add(std::unique_ptr<T> term) {
    T* raw = term.get();
    AddTerm(std::move(term));
    return raw;
  }
  void AddTerm(std::unique_ptr<OcpTerm> term);
  const std::vector<std::unique_ptr<OcpTerm>>& terms() const { return terms_; }

  /// u_{−1}: the previously applied command (parameter of the node k = 0).
  Eigen::VectorXd u_prev;
  Eigen::VectorXd z_lower, z_upper;
  LinearConstraints constraints;
  /// Typical magnitude of each decision variable (1 for rad, rad/s; e.g. 1e4 for Pa), used by
  /// back-ends to scale the problem and by MaxViolation. Default: ones.
  Eigen::VectorXd variable_scale;

  /// Lower-triangular (row ≥ col) structure of the cost Hessian: the union of the node blocks.
  const std::vector<int>& hessian_rows() const { return hess_rows_; }
  const std::vector<int>& hessian_cols() const { return hess_cols_; }
  int hessian_nonzeros() const { return static_cast<int>(hess_rows_.size()); }

  /// Cost at z; optionally its gradient (size num_vars) and the Hessian values in the structure
  /// above (size hessian_nonzeros), each may be null.
  double Evaluate(const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::VectorXd* grad,
                  double* hessian_values);
  double Cost(const Eigen::Ref<const Eigen::VectorXd>& z) { return Evaluate(z, nullptr, nullptr); }
  /// The soft rows' cost Σ ½ Z ξ² + ζ ξ at the optimal slacks ξ = max(0, lower − G z, G z − upper);
  /// with dz, also its one-sided directional derivative along dz (into *slope).
  double SoftPenalty(const Eigen::Ref<const Eigen::VectorXd>& z,
                     const Eigen::VectorXd* dz = nullptr, double* slope = nullptr) const;
  /// Cost(z) + SoftPenalty(z): the objective every back-end minimises.
  double Objective(const Eigen::Ref<const Eigen::VectorXd>& z) { return Cost(z) + SoftPenalty(z); }
  /// The cost of node k alone at z: its value, and (each may be null) its gradient and full
  /// symmetric Hessian with respect to the node vector w_k (node_size; the entries that are not
  /// decision variables, NodeIndex < 0, are included as computed). No allocation.
  double EvaluateNode(int k, const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::VectorXd* grad,
                      Eigen::MatrixXd* hess);
  /// Every active term's Prepare at nodes first..N of z (OcpTerm::Prepare). No allocation.
  void PrepareNodes(const Eigen::Ref<const Eigen::VectorXd>& z, int first);

  /// G z (size num_rows).
  void ConstraintValues(const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::Ref<Eigen::VectorXd> g) const;
  /// Largest scaled violation at z of the hard constraints: a bound's excess over its variable's
  /// scale, a hard row's excess over max_j |G_rj|·scale_j (the row in the variables' units).
  /// 0 if feasible, +inf if z is not finite or of the wrong size.
  double MaxViolation(const Eigen::Ref<const Eigen::VectorXd>& z) const;

  /// Writes the node vector w_k of z.
  void NodeVector(int k, const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::VectorXd* w) const;
  /// Global index of node-local entry i of node k, or −1 if it is not a decision variable.
  int NodeIndex(int k, int i) const { return node_index_[k][i]; }

 private:
  OcpDims dims_;
  std::vector<std::unique_ptr<OcpTerm>> terms_;
  std::vector<std::vector<int>> node_index_;
  std::vector<Eigen::MatrixXi> node_hess_slot_;  ///< (i, j), i ≥ j → slot or −1
  std::vector<int> hess_rows_, hess_cols_;
  Eigen::VectorXd w_, node_grad_;
  Eigen::MatrixXd node_hess_;
  mutable Eigen::VectorXd g_scratch_, dg_scratch_, row_scale_scratch_;
};

/// What a solver returns and is warm-started from.
struct OcpSolution {
  Eigen::VectorXd z;                 ///< primal (num_vars)
  /// Multipliers of the back-end's own rows and variables (Ipopt: the Ocp's rows, then one more
  /// row per two-sided soft row; z, then one slack per soft row), for its warm start.
  Eigen::VectorXd lambda;
  Eigen::VectorXd z_lower_mult, z_upper_mult;
  bool has_multipliers = false;
  SolveStatus status = SolveStatus::kNotRun;
  int iterations = 0;
  double cost = 0;                   ///< Ocp::Objective of z (the soft rows' penalty included)
  double max_violation = 0;          ///< Ocp::MaxViolation of z (scaled)
  double solve_time_s = 0;
};

/// A back-end. Solve uses solution->z (if sized num_vars) as the initial guess and writes the
/// result into it. Never throws for numerical outcomes; returns a status.
class OcpSolver {
 public:
  virtual ~OcpSolver() = default;
  virtual SolveStatus Solve(Ocp& ocp, OcpSolution* solution) = 0;
  virtual std::string name() const = 0;
};

}  // namespace softmpc
