#include "model/actuation.h"

#include <gtest/gtest.h>

#include "tests/model/test_arms.h"

namespace softmpc {
namespace {

using testing::MakeArm;
using testing::RandomVector;

TEST(Actuation, DefaultHexagonIsRegularWithCircumradiusPmax) {
  // Independent geometry: vertices p_max·c_j and −p_max·c_j at 60° steps, inradius p_max·√3/2.
  const double pmax = 65e3;
  Hexagon hex = SegmentHexagon(DefaultChamberDirections(), pmax);
  for (int k = 0; k < 6; ++k) {
    EXPECT_NEAR(hex.h(k), pmax * std::sqrt(3.0) / 2, 1e-9);
    const double a = M_PI / 3 * k;
    const Eigen::Vector2d vertex(pmax * std::cos(a), pmax * std::sin(a));
    EXPECT_LE((hex.H * vertex - hex.h).maxCoeff(), 1e-9);
    EXPECT_NEAR((hex.H * vertex - hex.h).maxCoeff(), 0.0, 1e-9);  // on the boundary
  }
}

TEST(Actuation, ChamberPressuresStayInLimitsAndRoundTripInsideHexagon) {
  ArmModel model = MakeArm(2, 1);
  std::mt19937_64 rng(20);
  Eigen::VectorXd p(6), u_back(4);
  int inside = 0, outside = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::VectorXd u = RandomVector(rng, 4, 80e3);
    const bool sat = PseudoToChamber(model, u, p);
    EXPECT_GE(p.minCoeff(), 0.0);
    EXPECT_LE(p.maxCoeff(), model.p_max());
    ChamberToPseudo(model, p, u_back);
    const bool in = HexagonLoad(model, u) <= 1.0;
    EXPECT_EQ(sat, !in);
    if (in) {
      ++inside;
      EXPECT_LT((u_back - u).norm(), 1e-9);
      // the minimum shift: some chamber of every segment is at 0
      EXPECT_NEAR(p.head<3>().minCoeff(), 0.0, 1e-9);
      EXPECT_NEAR(p.tail<3>().minCoeff(), 0.0, 1e-9);
    } else {
      ++outside;
      // saturated onto the boundary, same bending direction
      EXPECT_NEAR(HexagonLoad(model, u_back), 1.0, 1e-9);
      for (int s = 0; s < 2; ++s) {
        const Eigen::Vector2d a = u.segment<2>(2 * s), b = u_back.segment<2>(2 * s);
        EXPECT_NEAR(a.x() * b.y() - a.y() * b.x(), 0.0, 1e-6 * a.norm() * b.norm());
        EXPECT_GE(a.dot(b), 0.0);
      }
    }
  }
  EXPECT_GT(inside, 100);
  EXPECT_GT(outside, 100);
}

TEST(Actuation, HexagonIsExactlyTheReachableSet) {
  // Every u reachable by some p ∈ [0, p_max]³ satisfies H u ≤ h, and every vertex of the box
  // maps onto or inside the hexagon, with the six non-trivial ones on its vertices.
  ArmModel model = MakeArm(1, 1);
  Eigen::MatrixXd H;
  Eigen::VectorXd h;
  ActuationPolytope(model, &H, &h);
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> dist(0, model.p_max());
  for (int i = 0; i < 1000; ++i) {
    Eigen::Vector3d p(dist(rng), dist(rng), dist(rng));
    Eigen::Vector2d u = DefaultChamberDirections() * p;
    EXPECT_LE((H * u - h).maxCoeff(), 1e-9);
  }
  // And no larger than that set: every face of the hexagon is touched by the image of a corner
  // of the pressure box (its support equals h_i), so a hexagon grown by any factor fails here.
  auto faces_touched = [](const Eigen::MatrixXd& H, const Eigen::VectorXd& h,
                          const Eigen::Matrix<double, 2, 3>& C, double p_max) {
    for (int i = 0; i < H.rows(); ++i) {
      double support = -INFINITY;
      for (int mask = 0; mask < 8; ++mask) {
        const Eigen::Vector3d p = p_max * Eigen::Vector3d((mask & 1) != 0, (mask & 2) != 0,
                                                          (mask & 4) != 0);
        support = std::max(support, H.row(i).dot(C * p));
      }
      EXPECT_NEAR(support, h[i], 1e-9 * std::abs(h[i])) << "face " << i;
    }
  };
  ASSERT_EQ(H.rows(), 6);
  faces_touched(H, h, DefaultChamberDirections(), model.p_max());
  // A generic (identified) C is handled too.
  Eigen::Matrix<double, 2, 3> C;
  C << 1.1, -0.4, -0.6, 0.1, 0.9, -0.8;
  Hexagon hex = SegmentHexagon(C, 1.0);
  for (int mask = 0; mask < 8; ++mask) {
    Eigen::Vector3d p((mask & 1) != 0, (mask & 2) != 0, (mask & 4) != 0);
    EXPECT_LE((hex.H * (C * p) - hex.h).maxCoeff(), 1e-12);
  }
  faces_touched(hex.H, hex.h, C, 1.0);
}

TEST(Actuation, NonFiniteInputIsNeverPassedOn) {
  ArmModel model = MakeArm(2, 1);
  Eigen::VectorXd u(4), p(6);
  u << std::nan(""), 1e3, INFINITY, -2e3;
  EXPECT_TRUE(PseudoToChamber(model, u, p));
  EXPECT_TRUE(p.allFinite());
  EXPECT_GE(p.minCoeff(), 0.0);
  EXPECT_LE(p.maxCoeff(), model.p_max());
  EXPECT_TRUE(SaturateToHexagon(model, u));
  EXPECT_TRUE(u.allFinite());
}

}  // namespace
}  // namespace softmpc
