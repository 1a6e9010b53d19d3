// The applied-command filter: any candidate (NaN, huge, far away) ends finite, inside the
// hexagons (chamber pressures in [0, p_max]) and within the rate limit of the previous command.
#include "controllers/command_limiter.h"

#include <gtest/gtest.h>

#include <random>

#include "model/actuation.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

TEST(CommandLimiterTest, AnyCandidateBecomesAdmissible) {
  const ArmModel model = Sopra();
  for (const auto saturation :
       {CommandLimiter::Saturation::kLine, CommandLimiter::Saturation::kRadial})
  for (double box : {0.0, 40000.0}) {
    CommandLimiter lim(model, 5000, box, saturation);
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> big(-2e5, 2e5);
    std::uniform_int_distribution<int> pick(0, 9);
    Eigen::VectorXd u_prev = Eigen::VectorXd::Zero(4), p(6);
    bool reached_limit = false;
    for (int step = 0; step < 3000; ++step) {
      Eigen::VectorXd u(4);
      for (int i = 0; i < 4; ++i) {
        const int c = pick(rng);
        u[i] = c == 0 ? std::nan("") : c == 1 ? std::numeric_limits<double>::infinity() : big(rng);
      }
      lim.Apply(u_prev, u);
      ASSERT_TRUE(lim.Admissible(u_prev, u)) << u.transpose();
      ASSERT_LE(HexagonLoad(model, u), 1.0);
      // The limits themselves, not only the limiter's own Admissible(): the rate per entry and,
      // in box mode, the box.
      ASSERT_TRUE(u.allFinite());
      ASSERT_LE((u - u_prev).cwiseAbs().maxCoeff(), 5000 * (1 + 1e-12));
      if (box > 0) {
        ASSERT_LE(u.cwiseAbs().maxCoeff(), box * (1 + 1e-12));
      }
      lim.ToChambers(u, p);
      ASSERT_TRUE(p.allFinite());
      ASSERT_GE(p.minCoeff(), 0.0);
      ASSERT_LE(p.maxCoeff(), model.p_max());
      if (HexagonLoad(model, u) >= 1 - 1e-9 ||
          (box > 0 && u.cwiseAbs().maxCoeff() >= box * (1 - 1e-9)))
        reached_limit = true;
      // The chambers reproduce u exactly (no clipping happened inside PseudoToChamber).
      Eigen::VectorXd back(4);
      ChamberToPseudo(model, p, back);
      ASSERT_LT((back - u).norm(), 1e-6);
      u_prev = u;
    }
    // The walk reached a limit (the test exercises the cut): some step ended on the hexagon's
    // boundary or, in box mode, on the box.
    EXPECT_TRUE(reached_limit) << "box " << box;
  }
}

TEST(CommandLimiterTest, AdmissibleCandidateIsUnchanged) {
  const ArmModel model = Sopra();
  CommandLimiter lim(model, 5000, 0);
  const Eigen::Vector4d prev(10000, -5000, 2000, 3000);
  Eigen::VectorXd u = prev + Eigen::Vector4d(4000, -4000, 100, -4999);
  const Eigen::VectorXd u0 = u;
  EXPECT_FALSE(lim.Apply(prev, u));
  EXPECT_EQ(u, u0);
  // Beyond the rate: clipped to exactly the limit.
  u = prev + Eigen::Vector4d(8000, 0, 0, 0);
  EXPECT_TRUE(lim.Apply(prev, u));
  EXPECT_DOUBLE_EQ(u[0], prev[0] + 5000);
}

// On a hexagon's boundary with a candidate beyond it: back along the line the command stays where
// it is; scaled towards 0 it moves along the boundary, in the candidate's direction (every other
// case of both: AnyCandidateBecomesAdmissible).
TEST(CommandLimiterTest, RadialSaturationSlidesAlongTheBoundaryWhereTheLineHolds) {
  const ArmModel model = Sopra();
  CommandLimiter line(model, 5000, 0), radial(model, 5000, 0, CommandLimiter::Saturation::kRadial);
  Eigen::VectorXd prev = Eigen::Vector4d(1e6, 2e5, 0, 0);
  line.ProjectAdmissible(prev);  // segment 1 on its boundary
  ASSERT_GT(HexagonLoad(model, prev), 1 - 1e-6);
  // Outwards and a little sideways, within the rate limit of prev.
  const Eigen::Vector2d out = prev.head<2>() * 1.02 + Eigen::Vector2d(0, 3000);
  Eigen::VectorXd u = prev;
  u.head<2>() = out;
  Eigen::VectorXd held = u, slid = u;
  line.Apply(prev, held);
  radial.Apply(prev, slid);
  EXPECT_LT((held - prev).norm(), 1e-6 * prev.norm());  // the line leaves at once: held
  EXPECT_GT((slid - prev).norm(), 100.0);                // radial: moved
  const double cross = slid[0] * out[1] - slid[1] * out[0];
  EXPECT_LT(std::abs(cross), 1e-9 * out.squaredNorm());  // along the candidate's direction
  EXPECT_GT(HexagonLoad(model, slid), 1 - 1e-6);          // on the boundary
  EXPECT_TRUE(radial.Admissible(prev, slid));
}

TEST(CommandLimiterTest, ProjectsOutsidePointsOntoTheHexagon) {
  const ArmModel model = Sopra();
  CommandLimiter lim(model, 5000, 0);
  Eigen::VectorXd u = Eigen::Vector4d(1e6, 1e6, std::nan(""), -3e5);
  EXPECT_TRUE(lim.ProjectAdmissible(u));
  EXPECT_TRUE(u.allFinite());
  EXPECT_LE(HexagonLoad(model, u), 1.0);
  EXPECT_GT(HexagonLoad(model, u), 1.0 - 1e-6);  // on the boundary, not shrunk needlessly
}

}  // namespace
}  // namespace softmpc
