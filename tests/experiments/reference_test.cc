#include <gtest/gtest.h>

#include <numbers>

#include "experiments/reference.h"

namespace softmpc {
namespace {

TEST(Reference, CircleStartsAtAngleAndRunsCounterClockwise) {
  ReferenceSpec s;
  s.type = ReferenceType::kCircle;
  s.centre_m = {0.01, -0.02, -0.26};
  s.radius_m = 0.1;
  s.period_s = 8;
  s.turns = 2;
  s.start_s = 1;
  const Reference r(s);
  EXPECT_TRUE(r.At(0).isApprox(Eigen::Vector3d(0.11, -0.02, -0.26)));       // holds before start
  EXPECT_TRUE(r.At(1 + 2).isApprox(Eigen::Vector3d(0.01, 0.08, -0.26)));    // quarter lap: +y
  EXPECT_TRUE(r.At(1 + 4).isApprox(Eigen::Vector3d(-0.09, -0.02, -0.26)));  // half lap
  EXPECT_TRUE(r.At(100).isApprox(Eigen::Vector3d(0.11, -0.02, -0.26)));     // holds the end
  EXPECT_DOUBLE_EQ(r.EndTime(), 17);
  s.clockwise = true;
  EXPECT_NEAR(Reference(s).At(3).y(), -0.12, 1e-12);
}

TEST(Reference, SquareWalksThePerimeterAtConstantSpeed) {
  ReferenceSpec s;
  s.type = ReferenceType::kSquare;
  s.centre_m = {0, 0, -0.24};
  s.side_m = 0.24;
  s.period_s = 16;  // 4 s per edge
  const Reference r(s);
  EXPECT_TRUE(r.At(0).isApprox(Eigen::Vector3d(0.12, 0, -0.24)));
  EXPECT_TRUE(
      r.At(2).isApprox(Eigen::Vector3d(0.12, 0.12, -0.24)));  // first corner after half an edge
  EXPECT_TRUE(r.At(4).isApprox(Eigen::Vector3d(0.0, 0.12, -0.24)));
  EXPECT_TRUE(r.At(6).isApprox(Eigen::Vector3d(-0.12, 0.12, -0.24)));
  EXPECT_TRUE(r.At(10).isApprox(Eigen::Vector3d(-0.12, -0.12, -0.24)));
  EXPECT_TRUE(r.At(14).isApprox(Eigen::Vector3d(0.12, -0.12, -0.24)));
  EXPECT_TRUE(r.At(15).isApprox(Eigen::Vector3d(0.12, -0.06, -0.24)));
  const auto corners = r.Corners();
  ASSERT_EQ(corners.size(), 4u);
  EXPECT_DOUBLE_EQ(corners[0].time_s, 2);
  EXPECT_TRUE(corners[0].incoming.isApprox(Eigen::Vector3d(0, 1, 0)));
  EXPECT_TRUE(corners[0].outgoing.isApprox(Eigen::Vector3d(-1, 0, 0)));
  EXPECT_TRUE(corners[2].point.isApprox(Eigen::Vector3d(-0.12, -0.12, -0.24)));
  EXPECT_DOUBLE_EQ(corners[3].time_s, 14);
  // The reference itself never passes a corner along its incoming direction.
  for (const auto& c : corners) {
    for (double t = 0; t < 16; t += 0.01) EXPECT_LE((r.At(t) - c.point).dot(c.incoming), 1e-12);
  }
}

TEST(Reference, FigureEightStepsAndHold) {
  ReferenceSpec f;
  f.type = ReferenceType::kFigure8;
  f.centre_m = {0, 0, -0.25};
  f.width_m = 0.2;
  f.height_m = 0.1;
  f.period_s = 4;
  const Reference r(f);
  EXPECT_TRUE(r.At(0).isApprox(f.centre_m));
  EXPECT_NEAR(r.At(1).x(), 0.1, 1e-12);     // φ = π/2
  EXPECT_NEAR(r.At(0.5).y(), 0.05, 1e-12);  // sin 2φ = 1 at φ = π/4

  ReferenceSpec s;
  s.type = ReferenceType::kSteps;
  s.points = {{0, 0, -0.2}, {0.05, 0, -0.2}, {0, 0.05, -0.2}};
  s.hold_s = 2;
  const Reference st(s);
  EXPECT_EQ(st.At(1.99), s.points[0]);
  EXPECT_EQ(st.At(2.0), s.points[1]);
  EXPECT_EQ(st.At(99), s.points[2]);
  EXPECT_DOUBLE_EQ(st.EndTime(), 6);

  ReferenceSpec h;
  h.type = ReferenceType::kHold;
  h.point = {0.01, 0.02, -0.2};
  EXPECT_EQ(Reference(h).At(5), h.point);
  EXPECT_TRUE(Reference(h).Corners().empty());
}

}  // namespace
}  // namespace softmpc
