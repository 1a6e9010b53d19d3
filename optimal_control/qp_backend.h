// The QP back-end of the structured SQP (SqpOptions::qp_backend, MPC key solver.qp): the same
// stage-wise QP (riccati_qp.h) solved either by the Riccati interior point (O(N) in the horizon,
// riccati_qp.h) or condensed onto the inputs and solved by a dual active set (O(N³) dense
// algebra, condensed_qp.h), behind one Setup / Solve with the RiccatiQpSolution contract.
//
//   riccati    always the interior point
//   condensed  always the active set
//   auto       chosen per problem size at the first Solve after Setup (Setup may see a QP whose
//              bounds and soft rows are not filled in yet): condensed when the condensed QP has at
//              most kAutoCondensedMaxVariables variables (free x_0 components + Σ nu_k + soft rows)
//              — the crossover measured on closed-loop QPs, docs/solver.md "Condensed QP"
#pragma once

#include <string>

#include "optimal_control/condensed_qp.h"
#include "optimal_control/riccati_qp.h"

namespace softmpc {

/// auto picks the condensed solver up to this many condensed variables (docs/solver.md).
inline constexpr int kAutoCondensedMaxVariables = 128;

/// The number of variables of qp condensed (condensed_qp.h: free x_0 components, every input,
/// one slack per soft general row).
int CondensedVariables(const StageQp& qp);

/// True if `name` is riccati, condensed or auto.
bool IsQpBackend(const std::string& name);

class StageQpSolver {
 public:
  /// backend: riccati | condensed | auto (std::invalid_argument otherwise, naming the value).
  StageQpSolver(const std::string& backend, const RiccatiQpOptions& riccati,
                const CondensedQpOptions& condensed = {});
  /// Sizes the solution and the chosen solver for qp's sizes; under auto the choice is made
  /// again at the next Solve.
  void Setup(const StageQp& qp, RiccatiQpSolution* solution);
  /// Solves qp (auto: deciding first if Setup was called since the last decision).
  QpStatus Solve(const StageQp& qp, RiccatiQpSolution* solution);
  /// The solver in use (after the first Solve under auto): true for the condensed active set.
  bool uses_condensed() const { return use_condensed_; }
  const std::string& backend() const { return backend_; }

 private:
  std::string backend_;
  bool use_condensed_ = false;
  bool decided_ = false;  ///< auto: chosen since the last Setup
  RiccatiQpSolver riccati_;
  CondensedQpSolver condensed_;
};

}  // namespace softmpc
