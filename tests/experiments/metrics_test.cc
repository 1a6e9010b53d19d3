#include <gtest/gtest.h>

#include <cmath>

#include "experiments/metrics.h"
#include "experiments/reference.h"
#include "model/arm_data.h"
#include "model/kinematics.h"

namespace softmpc {
namespace {

LogRow Row(double t, const Eigen::Vector3d& ref, const Eigen::Vector3d& tip) {
  LogRow r;
  r.time_s = t;
  r.ref = ref;
  r.tip = tip;
  r.q = Eigen::Vector2d::Zero();
  r.dq = Eigen::Vector2d::Zero();
  r.p_cmd = Eigen::Vector3d::Zero();
  r.p_meas = Eigen::Vector3d::Zero();
  return r;
}

RunLog FourRows() {
  RunLog log;
  log.nq = 2;
  log.num_chambers = 3;
  const Eigen::Vector3d o = Eigen::Vector3d::Zero();
  log.rows = {Row(0.0, o, {0.03, 0.04, 0}), Row(0.1, o, {0, 0, 0.1}), Row(0.2, o, {0, 0, 0}),
              Row(0.3, o, {0.06, 0.08, 0})};
  log.rows[0].p_cmd << 0, 100, 65000;
  log.rows[1].p_cmd << -1, 0, 0;
  log.rows[2].p_cmd << 0, 0, 65000.5;
  log.rows[3].p_cmd << NAN, 0, 0;
  for (int i = 0; i < 4; ++i) log.rows[i].solve_ms = i + 1;
  log.rows[1].deadline_miss = true;
  log.rows[2].fallback = log.rows[3].fallback = true;
  log.rows[1].contacts = 2;
  log.rows[3].contacts = 1;
  return log;
}

// Expected values computed by hand (see each comment).
TEST(Metrics, HandComputedErrorsLimitsTimingAndClearance) {
  MetricsOptions o;
  o.p_max_pa = 65000;
  o.obstacles = {MakeSphere({0.1, 0, 0}, 0.02), MakeSphere({0, 0, 0}, 0.01)};
  const RunMetrics m = ComputeMetrics(FourRows(), o);
  EXPECT_EQ(m.samples, 4);
  // e = 0.05, 0.1, 0, 0.1 → sqrt(0.0225 / 4)
  EXPECT_NEAR(m.rmse_m, 0.075, 1e-15);
  EXPECT_NEAR(m.max_err_m, 0.1, 1e-15);
  // in-plane (z removed): 0.05, 0, 0, 0.1 → sqrt(0.0125 / 4)
  EXPECT_NEAR(m.rmse_plane_m, std::sqrt(0.003125), 1e-15);
  EXPECT_NEAR(m.max_err_plane_m, 0.1, 1e-15);
  // p_cmd: row 1 below 0, row 2 above p_max, row 3 NaN
  EXPECT_EQ(m.limit_violations, 3);
  // solve 1, 2, 3, 4 ms: p50 = 2.5; p99 at h = 3·0.99 = 2.97 → 3 + 0.97
  EXPECT_DOUBLE_EQ(m.solve_ms_p50, 2.5);
  EXPECT_NEAR(m.solve_ms_p99, 3.97, 1e-12);
  EXPECT_DOUBLE_EQ(m.solve_ms_max, 4);
  EXPECT_EQ(m.deadline_misses, 1);
  EXPECT_EQ(m.fallbacks, 2);
  EXPECT_EQ(m.contacts, 2);
  // Row 2's tip is at the centre of the second obstacle: clearance −r.
  EXPECT_NEAR(m.min_clearance_m, -0.01, 1e-15);
  EXPECT_EQ(m.obstacle_hits, 1);
  EXPECT_TRUE(std::isnan(m.corner_overshoot_m));

  o.obstacles = {MakeSphere({0.1, 0, 0}, 0.02)};
  // nearest approach: row 0, ‖(0.03, 0.04, 0) − (0.1, 0, 0)‖ = sqrt(0.0065)
  EXPECT_NEAR(ComputeMetrics(FourRows(), o).min_clearance_m, std::sqrt(0.0065) - 0.02, 1e-15);
  o.obstacles.clear();
  EXPECT_TRUE(std::isnan(ComputeMetrics(FourRows(), o).min_clearance_m));
}

// Whole-arm clearance: the straight SoPrA hangs along −z, its first section's quarter points at
// z = −L/4·k (L = 0.125 m); a sphere 5 cm beside the third one is 5 cm − r − ρ away (ρ the arm's
// radius there). Bent, the sampled clearance agrees with a dense sampling of the same arcs (the
// arm in 40 sections per segment) to within the sampling's reach, and never below it. The RMSE
// away from obstacles counts only the rows whose reference is more than the margin outside.
TEST(Metrics, WholeArmClearanceAgainstHandAndDenseSamplingAndRmseAwayFromObstacles) {
  auto arm = std::make_shared<const ArmModel>(
      ArmModel::FromYaml(std::string(SOFTMPC_SOURCE_DIR) + "/config/arms/sopra.yaml"));
  const double rho = arm->section_radius(0);
  ASSERT_GE(rho, 0.028 / 2 - 1e-12);  // between the segment's top and base radii
  ASSERT_LE(rho, 0.035 / 2 + 1e-12);
  RunLog log;
  log.nq = 4;
  log.num_chambers = 6;
  auto row = [&](double t, const Eigen::Vector4d& q, const Eigen::Vector3d& ref) {
    LogRow r;
    r.time_s = t;
    r.ref = ref;
    r.tip = ref + Eigen::Vector3d(0.001 * (t + 1), 0, 0);  // errors 1, 2, 3 mm
    r.q = q;
    r.dq = Eigen::Vector4d::Zero();
    r.p_cmd = r.p_meas = Eigen::VectorXd::Zero(6);
    return r;
  };
  const Eigen::Vector3d centre(0.05, 0, -0.09375);
  log.rows = {row(0, Eigen::Vector4d::Zero(), {0, 0, -0.29}),
              row(1, Eigen::Vector4d::Zero(), centre + Eigen::Vector3d(0, 0.03, 0)),
              row(2, Eigen::Vector4d::Zero(), {0, 0.2, -0.29})};
  MetricsOptions o;
  o.p_max_pa = 65000;
  o.arm = arm;
  o.obstacles = {MakeSphere(centre, 0.02)};
  RunMetrics m = ComputeMetrics(log, o);
  EXPECT_NEAR(m.min_arm_clearance_m, 0.05 - 0.02 - rho, 1e-12);
  EXPECT_EQ(m.arm_obstacle_hits, 0);
  // Rows 0 and 2 have their reference more than 5 cm outside the sphere (errors 1 and 3 mm).
  EXPECT_NEAR(m.rmse_away_m, std::sqrt((1e-6 + 9e-6) / 2), 1e-12);
  o.obstacles = {MakeSphere(centre, 0.04)};  // now the arm is inside: 5 cm − 4 cm − ρ < 0
  m = ComputeMetrics(log, o);
  EXPECT_EQ(m.arm_obstacle_hits, 3);
  EXPECT_LT(m.min_arm_clearance_m, 0);

  // Bent, against the dense arcs.
  ArmParams dense_params = arm->params();
  for (auto& s : dense_params.segments) s.sections = 40;
  const ArmModel dense = ArmModel::FromParams(dense_params);
  ArmData data = dense.MakeData();
  const Eigen::Vector4d q(0.5, -0.3, 0.8, 0.4);
  Eigen::VectorXd qd(dense.nq());
  for (int i = 0; i < dense.num_sections(); ++i)
    qd.segment<2>(2 * i) = q.segment<2>(2 * dense.segment_of_section(i)) / 40;
  Kinematics(dense, data, qd);
  const ObstacleSpec sphere = MakeSphere({0.03, -0.02, -0.2}, 0.015);
  double dense_min = INFINITY;
  for (std::size_t f = 1; f < data.frames.size(); ++f) {
    // frames after each section end carry the radius of that section; connector ends the last.
    const int section = std::min<int>(static_cast<int>(f) - 1 - [&] {
      int connectors = 0;
      for (int s = 0; s < dense.num_segments(); ++s)
        if (data.frame_of_segment_end[s] < static_cast<int>(f)) ++connectors;
      return connectors;
    }(), dense.num_sections() - 1);
    dense_min = std::min(dense_min, (data.frames[f].translation() - sphere.center).norm() -
                                        sphere.radius_m - dense.section_radius(section));
  }
  log.rows = {row(0, q, {0, 0, -0.29})};
  o.obstacles = {sphere};
  m = ComputeMetrics(log, o);
  EXPECT_GE(m.min_arm_clearance_m, dense_min - 1e-3);  // quarter samples of 40-section arcs
  EXPECT_LT(m.min_arm_clearance_m, dense_min + 2e-3);
  // Without the arm (or obstacles) it is not computed.
  o.arm = nullptr;
  EXPECT_TRUE(std::isnan(ComputeMetrics(log, o).min_arm_clearance_m));
}

TEST(Metrics, SkipDropsEarlyRowsFromTrackingButNotFromViolations) {
  MetricsOptions o;
  o.p_max_pa = 65000;
  o.skip_s = 0.15;
  const RunMetrics m = ComputeMetrics(FourRows(), o);
  EXPECT_EQ(m.samples, 2);
  EXPECT_NEAR(m.rmse_m, std::sqrt(0.01 / 2), 1e-15);  // rows 2, 3: e = 0, 0.1
  EXPECT_EQ(m.limit_violations, 3);
  EXPECT_EQ(m.contacts, 1);
}

TEST(Metrics, PercentileInterpolatesOrderStatistics) {
  EXPECT_DOUBLE_EQ(Percentile({5, 1, 3}, 0.5), 3);
  EXPECT_DOUBLE_EQ(Percentile({10, 0}, 0.25), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({7}, 0.99), 7);
  EXPECT_TRUE(std::isnan(Percentile({}, 0.5)));
}

TEST(Metrics, LagOfADelayedFollowerIsItsDelay) {
  ReferenceSpec s;
  s.type = ReferenceType::kCircle;
  s.radius_m = 0.1;
  s.period_s = 2;
  s.turns = 5;
  const Reference ref(s);
  RunLog log;
  log.nq = 2;
  log.num_chambers = 3;
  const double dt = 0.05;
  for (int k = 0; k < 200; ++k)
    log.rows.push_back(Row(k * dt, ref.At(k * dt), ref.At(k * dt - 3 * dt)));
  MetricsOptions o;
  o.p_max_pa = 1;
  o.skip_s = 0.5;
  EXPECT_NEAR(ComputeMetrics(log, o).mean_lag_s, 0.15, 1e-3);
  for (auto& r : log.rows) r.tip = r.ref;
  EXPECT_NEAR(ComputeMetrics(log, o).mean_lag_s, 0.0, 1e-12);
  EXPECT_NEAR(ComputeMetrics(log, o).rmse_m, 0.0, 1e-15);
}

TEST(Metrics, CornerOvershootAlongTheIncomingEdge) {
  ReferenceSpec s;
  s.type = ReferenceType::kSquare;
  s.side_m = 0.2;
  s.period_s = 8;  // 2 s per edge; corners at 1, 3, 5, 7 s
  const Reference ref(s);
  MetricsOptions o;
  o.p_max_pa = 1;
  o.corners = ref.Corners();
  RunLog log;
  log.nq = 2;
  log.num_chambers = 3;
  for (int k = 0; k <= 80; ++k) log.rows.push_back(Row(k * 0.1, ref.At(k * 0.1), ref.At(k * 0.1)));
  // Exact tracking: the tip touches each corner and never passes it.
  EXPECT_NEAR(ComputeMetrics(log, o).corner_overshoot_m, 0.0, 1e-15);
  // A tip at 80 % of the reference stays 0.02 m short of every corner.
  for (auto& r : log.rows) r.tip = 0.8 * r.ref;
  EXPECT_NEAR(ComputeMetrics(log, o).corner_overshoot_m, -0.02, 1e-15);
  // Running 7 mm past the third corner (−0.1, −0.1) along its incoming direction (0, −1).
  log.rows[51].tip = Eigen::Vector3d(-0.1, -0.107, 0);
  EXPECT_NEAR(ComputeMetrics(log, o).corner_overshoot_m, 0.007, 1e-15);
  // A bulge off the outgoing edge later than a quarter edge after the corner is not overshoot.
  log.rows[51].tip = 0.8 * log.rows[51].ref;
  log.rows[56].tip = Eigen::Vector3d(-0.06, -0.109, 0);  // t = 5.6 s > 5 + 2/4
  EXPECT_NEAR(ComputeMetrics(log, o).corner_overshoot_m, -0.02, 1e-15);
}


// A reference moving 1 cm per row along x; the tip follows it exactly, then zig-zags ±3 mm in y
// around it (each step of the tip is sqrt(0.01² + 0.006²) long), then holds still.
TEST(Metrics, PathRatioIsOneOnThePathAndGrowsWithAZigZag) {
  auto run = [](int mode) {
    RunLog log;
    log.nq = 2;
    log.num_chambers = 3;
    for (int k = 0; k < 11; ++k) {
      const Eigen::Vector3d ref(0.01 * k, 0, -0.2);
      Eigen::Vector3d tip = ref;
      if (mode == 1) tip.y() = (k % 2 ? 0.003 : -0.003);
      if (mode == 2) tip = Eigen::Vector3d(0, 0, -0.2);
      log.rows.push_back(Row(0.1 * k, ref, tip));
    }
    MetricsOptions o;
    o.p_max_pa = 65000;
    return ComputeMetrics(log, o);
  };
  EXPECT_NEAR(run(0).path_ratio, 1.0, 1e-12);
  EXPECT_NEAR(run(1).path_ratio, std::hypot(0.01, 0.006) / 0.01, 1e-12);  // 1.166
  EXPECT_NEAR(run(2).path_ratio, 0.0, 1e-15);
  // skip_s drops the first rows from both path lengths.
  RunLog log;
  log.nq = 2;
  log.num_chambers = 3;
  log.rows = {Row(0, {0, 0, 0}, {0.5, 0, 0}), Row(1, {0, 0, 0}, {0, 0, 0}),
              Row(2, {0.01, 0, 0}, {0.02, 0, 0})};
  MetricsOptions o;
  o.skip_s = 0.5;
  EXPECT_NEAR(ComputeMetrics(log, o).path_ratio, 2.0, 1e-12);
  // A reference that does not move has no ratio.
  log.rows[2].ref = log.rows[1].ref;
  EXPECT_TRUE(std::isnan(ComputeMetrics(log, o).path_ratio));
}

}  // namespace
}  // namespace softmpc
