// Static equilibrium K q + g(q) = A u of the arm model, and its inverse.
#pragma once

#include <Eigen/Core>

#include "model/arm_data.h"
#include "model/arm_model.h"

namespace softmpc {

struct StaticSolveOptions {
  int max_iterations = 50;
  double tolerance = 1e-11;      ///< on ‖K q + g(q) − A u‖∞ (N·m)
  double fd_step = 1e-7;         ///< central difference step for ∂g/∂q (rad)
  bool IsValid(std::string* why) const;
};

struct StaticSolveResult {
  bool converged = false;
  int iterations = 0;
  double residual = 0;
};

/// Solves K q + g(q) = A u + tau_ext for q by Newton's method (∂g/∂q by central differences),
/// starting from q (in/out). tau_ext may be empty.
StaticSolveResult SolveStaticEquilibrium(const ArmModel& model, ArmData& data,
                                         const Eigen::Ref<const Eigen::VectorXd>& u,
                                         Eigen::Ref<Eigen::VectorXd> q,
                                         const StaticSolveOptions& options = {},
                                         const Eigen::Ref<const Eigen::VectorXd>& tau_ext =
                                             Eigen::VectorXd());

/// What StaticPseudoPressure needs besides the model, built once per model: the least-squares
/// solution operator of A (A is constant, so its column-pivoting QR is factored here, once, and
/// kept as the nu × nq matrix it applies) and the vectors of a solve. With one, a solve
/// allocates nothing.
struct StaticsWorkspace {
  explicit StaticsWorkspace(const ArmModel& model);
  Eigen::MatrixXd a_solve;  ///< u = a_solve · rhs is A.colPivHouseholderQr().solve(rhs)
  Eigen::VectorXd zero;     ///< q̇ = 0 (nq)
  Eigen::VectorXd rhs;      ///< K q + g(q) (nq)
};

/// Pseudo-pressures holding q statically: least-squares solution of A u = K q + g(q)
/// (exact when every segment has one section). Builds a StaticsWorkspace each call (allocates).
void StaticPseudoPressure(const ArmModel& model, ArmData& data,
                          const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Ref<Eigen::VectorXd> u);
/// The same with a workspace built for `model`: allocation-free, equal to the above to
/// round-off (tests/controllers/allocation_test.cc).
void StaticPseudoPressure(const ArmModel& model, ArmData& data,
                          const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Ref<Eigen::VectorXd> u,
                          StaticsWorkspace& workspace);

}  // namespace softmpc
