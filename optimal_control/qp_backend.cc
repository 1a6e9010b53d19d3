#include "optimal_control/qp_backend.h"

#include <cmath>
#include <stdexcept>

namespace softmpc {

int CondensedVariables(const StageQp& qp) {
  int n = 0;
  for (int i = 0; i < qp.nx[0]; ++i)
    if (!(qp.x_lo[0][i] == qp.x_hi[0][i] && std::isfinite(qp.x_lo[0][i]))) ++n;
  for (int k = 0; k <= qp.horizon; ++k) {
    n += qp.nu[k];
    for (int j = 0; j < qp.ng[k]; ++j)
      if ((qp.soft_quadratic[k][j] > 0 || qp.soft_linear[k][j] > 0) &&
          (std::isfinite(qp.g_lo[k][j]) || std::isfinite(qp.g_hi[k][j])))
        ++n;
  }
  return n;
}

bool IsQpBackend(const std::string& name) {
  return name == "riccati" || name == "condensed" || name == "auto";
}

StageQpSolver::StageQpSolver(const std::string& backend, const RiccatiQpOptions& riccati,
                             const CondensedQpOptions& condensed)
    : backend_(backend), riccati_(riccati), condensed_(condensed) {
  if (!IsQpBackend(backend))
    throw std::invalid_argument("QP back-end: expected riccati, condensed or auto, got '" +
                                backend + "'");
  use_condensed_ = backend == "condensed";
}

void StageQpSolver::Setup(const StageQp& qp, RiccatiQpSolution* solution) {
  if (backend_ == "auto") decided_ = false;
  if (use_condensed_)
    condensed_.Setup(qp, solution);
  else
    riccati_.Setup(qp, solution);
}

QpStatus StageQpSolver::Solve(const StageQp& qp, RiccatiQpSolution* solution) {
  if (backend_ == "auto" && !decided_) {
    use_condensed_ = CondensedVariables(qp) <= kAutoCondensedMaxVariables;
    decided_ = true;
  }
  return use_condensed_ ? condensed_.Solve(qp, solution) : riccati_.Solve(qp, solution);
}

}  // namespace softmpc
