// Inverse kinematics of the tip position by damped least squares on the PCC tip Jacobian:
//   Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ (r − E(q)),  q ← q + Δq (step capped to max_step_rad),
// iterated from the given q (warm start). Redundant arms keep the solution nearest the start.
#pragma once

#include <Eigen/Core>
#include <string>

#include "model/arm_data.h"
#include "model/arm_model.h"

namespace softmpc {

struct IkOptions {
  double damping = 0.01;        ///< λ (m): trades accuracy for smoothness near singularities
  int max_iterations = 50;
  double tolerance_m = 1e-6;    ///< stop when ‖r − E(q)‖ ≤ this
  double max_step_rad = 0.2;    ///< cap on ‖Δq‖∞ per iteration
  bool IsValid(std::string* why) const;
};

class StrictReader;
/// Reads the `ik` map of a controller's options (damping, max_iterations, tolerance_m,
/// max_step_rad; each bounded at its key) and refuses its other keys.
void ReadIkOptions(StrictReader& r, IkOptions* o);


struct IkResult {
  bool converged = false;
  int iterations = 0;
  double error_m = 0;           ///< ‖r − E(q)‖ at the returned q
};

/// Solves E(q) = target in place (q is the warm start and the result). Allocation-free.
IkResult SolveIk(const ArmModel& model, ArmData& data, const Eigen::Vector3d& target,
                 const IkOptions& options, Eigen::Ref<Eigen::VectorXd> q);

}  // namespace softmpc
