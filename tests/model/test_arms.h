// Arms for the model tests, built from the shipped SoPrA file.
#pragma once

#include <random>

#include "model/arm_model.h"

namespace softmpc::testing {

inline std::string SopraPath() { return std::string(SOFTMPC_SOURCE_DIR) + "/config/arms/sopra.yaml"; }

/// SoPrA's segments repeated to `segments` segments, each split into `sections`.
inline ArmModel MakeArm(int segments, int sections, double gravity = -1.0) {
  ArmParams p = LoadArmParams(SopraPath());
  std::vector<SegmentParams> segs;
  for (int s = 0; s < segments; ++s) {
    SegmentParams sp = p.segments[s % p.segments.size()];
    sp.sections = sections;
    segs.push_back(sp);
  }
  p.segments = segs;
  p.valves.assign(3 * segments, p.valves[0]);
  if (gravity >= 0) p.gravity_mps2 = gravity;
  return ArmModel::FromParams(p, "test arm");
}

inline Eigen::VectorXd RandomVector(std::mt19937_64& rng, int n, double scale) {
  std::uniform_real_distribution<double> dist(-scale, scale);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v(i) = dist(rng);
  return v;
}

}  // namespace softmpc::testing
