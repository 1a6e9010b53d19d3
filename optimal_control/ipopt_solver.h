// Ipopt back-end for any Ocp: exact cost gradient and (term-provided) Hessian, constant sparse
// constraint Jacobian, variables scaled by Ocp::variable_scale and rows by their largest scaled
// coefficient, warm start from the given
// solution (primal always; multipliers optionally), tolerance / iteration / CPU and wall time
// caps. Only this file pair touches Ipopt (the implementation hides it).
#pragma once

#include <memory>
#include <string>

#include "optimal_control/ocp.h"

namespace softmpc {

struct IpoptOptions {
  double tol = 1e-6;                 ///< Ipopt `tol` (scaled NLP error)
  double acceptable_tol = 1e-4;      ///< Ipopt `acceptable_tol`
  double constr_viol_tol = 1e-8;     ///< Ipopt `constr_viol_tol` (rows scaled to max coefficient 1)
  int max_iter = 100;                ///< Ipopt `max_iter`
  double max_cpu_time_s = 1.0;       ///< Ipopt `max_cpu_time`
  double max_wall_time_s = 1.0;      ///< wall-clock cap, enforced from the iteration callback
  int print_level = 0;               ///< Ipopt `print_level` (0: silent)
  std::string mu_strategy = "adaptive";           ///< "adaptive" or "monotone"
  std::string hessian_approximation = "exact";    ///< "exact" or "limited-memory"
  bool warm_start_multipliers = true;   ///< also pass the previous multipliers (warm_start_init_point)
  /// Scale of the Pa-valued decision variables; controllers write it into Ocp::variable_scale.
  double input_scale_pa = 1e4;
  bool IsValid(std::string* why) const;
};

class IpoptSolver : public OcpSolver {
 public:
  explicit IpoptSolver(const IpoptOptions& options = {});
  ~IpoptSolver() override;
  SolveStatus Solve(Ocp& ocp, OcpSolution* solution) override;
  std::string name() const override { return "ipopt"; }
  const IpoptOptions& options() const { return options_; }

 private:
  struct Impl;
  IpoptOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace softmpc
