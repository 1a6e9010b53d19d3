// Can an arm follow a reference statically inside its pressure limits? The static pressures
// along the path, as the largest hexagon load (the peak chamber pressure over p_max of the
// minimum-norm chamber pressures; 1 = on the limit). For each point: damped least squares IK
// (warm-started from the previous point), then, for a redundant arm, the least-load
// configuration along the Jacobian's null space (a scan of ±0.8 rad, IK re-solved from each
// shifted start), each with its static pseudo-pressure A⁺(K q + g(q)).
#pragma once

#include <Eigen/Core>
#include <functional>

#include "model/arm_model.h"

namespace softmpc {

struct Reachability {
  double peak_load = 0;       ///< max over the samples of the peak chamber pressure / p_max
  double worst_ik_error_m = 0;  ///< largest IK residual (a point the arm cannot reach at all)
  int samples = 0;
  /// Statically reachable with margin: peak_load ≤ limit and every IK residual ≤ 1 mm.
  bool Reachable(double limit = 0.9) const { return peak_load <= limit && worst_ik_error_m <= 1e-3; }
};

/// Samples path(t) at `samples` instants of [t0, t1].
Reachability StaticReachability(const ArmModel& arm, const std::function<Eigen::Vector3d(double)>& path,
                                double t0, double t1, int samples = 72);

}  // namespace softmpc
