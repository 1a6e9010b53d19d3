// The penalised MPC's reference detour (controllers/reference_detour.h): points outside the
// inflated sphere stay bit for bit, moved points lie on it, a path through it gets a detour
// without jumps, on the side facing the arm's axis for a path through the centre and on its own
// side for a path well off the centre.
#include "controllers/reference_detour.h"

#include <gtest/gtest.h>

#include <cmath>

namespace softmpc {
namespace {

// A straight horizontal path through (or beside) a sphere at (−0.07, 0.07, −0.26), tangent to
// the default circle there, sampled densely.
ReferencePreview Line(double offset_m, int n = 2001) {
  const Eigen::Vector3d o(-0.07, 0.07, -0.26);
  const Eigen::Vector3d tangent = Eigen::Vector3d(-1, -1, 0).normalized();
  const Eigen::Vector3d outward = Eigen::Vector3d(-1, 1, 0).normalized();  // away from the axis
  ReferencePreview p;
  for (int i = 0; i < n; ++i)
    p.points.push_back(o + (-0.1 + 0.2 * i / (n - 1)) * tangent + offset_m * outward);
  return p;
}

TEST(ReferenceDetour, LeavesOutsidePointsAndPutsInsidePointsOnTheSphereWithoutJumps) {
  const DetourSphere s{{-0.07, 0.07, -0.26}, 0.04};
  const Eigen::Vector3d axis_side = -Eigen::Vector3d(-1, 1, 0).normalized();
  for (double offset : {0.0, 0.01, -0.015, 0.03, -0.035}) {
    SCOPED_TRACE(offset);
    const ReferencePreview in = Line(offset);
    ReferencePreview out = in;
    DetourAroundSpheres({s}, &out);
    int moved = 0;
    double largest_step = 0, input_step = 0;
    for (std::size_t i = 0; i < in.points.size(); ++i) {
      const double d = (in.points[i] - s.center).norm();
      if (d >= s.radius_m) {
        EXPECT_EQ(out.points[i], in.points[i]);
      } else {
        ++moved;
        EXPECT_NEAR((out.points[i] - s.center).norm(), s.radius_m, 1e-12);
        // The side: towards the axis unless the path runs more than R/2 outside the centre.
        const double side = (out.points[i] - s.center).dot(axis_side);
        if (offset <= 0.0) {
          EXPECT_GE(side, -1e-12) << i;
        }
        if (offset >= 0.03) {
          EXPECT_LE(side, 1e-12) << i;
        }
      }
      if (i > 0) {
        largest_step = std::max(largest_step, (out.points[i] - out.points[i - 1]).norm());
        input_step = std::max(input_step, (in.points[i] - in.points[i - 1]).norm());
      }
    }
    EXPECT_GT(moved, 100);
    // Continuous: no step of the detour is more than a few input steps long (a jump across the
    // sphere would be 4 cm, 400 input steps).
    EXPECT_LT(largest_step, 10 * input_step);
  }
  // Outside every sphere: untouched; several spheres in turn.
  const DetourSphere far{{0.2, 0.0, -0.26}, 0.02};
  ReferencePreview out = Line(0.0);
  DetourAroundSpheres({far, s}, &out);
  ReferencePreview only = Line(0.0);
  DetourAroundSpheres({s}, &only);
  EXPECT_EQ(out.points, only.points);
  // A point at the projection's own centre goes to the axis side; a non-positive radius does
  // nothing.
  const Eigen::Vector3d q0 = s.center + 0.5 * s.radius_m * Eigen::Vector3d(-1, 1, 0).normalized();
  EXPECT_NEAR((DetourPoint(s, q0) - s.center).norm(), s.radius_m, 1e-12);
  EXPECT_GT((DetourPoint(s, q0) - s.center).dot(axis_side), 0);
  EXPECT_EQ(DetourPoint({s.center, 0.0}, s.center), s.center);
}

}  // namespace
}  // namespace softmpc
