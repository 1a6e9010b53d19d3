// The tip reference over the horizon: what the tracking term reads (ocp_terms.h) and what every
// controller is given (controllers/controller.h).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace softmpc {

/// Tip reference over the horizon: points[k] is r at time t + k·period, k = 0..N (world, m).
struct ReferencePreview {
  std::vector<Eigen::Vector3d> points;
};

}  // namespace softmpc
