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

/// Pseudo-pressures holding q statically: least-squares solution of A u = K q + g(q)
/// (exact when every segment has one section).
void StaticPseudoPressure(const ArmModel& model, ArmData& data,
                          const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Ref<Eigen::VectorXd> u);

}  // namespace softmpc
