// The controller-replay check (experiments/controller_replay.h): a controller's own closed-loop
// log, replayed through a fresh copy of it, gives back its commands; a log one row off does not;
// the statistics are the textbook ones; bad logs are refused.
#include "experiments/controller_replay.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <memory>
#include <string>

#include "controllers/factory.h"
#include "plants/cvode_plant.h"
#include "tests/common/arm_fixtures.h"
#include "tests/common/mpc_fixtures.h"

namespace softmpc {
namespace {

using testing::ShippedArm;
using testing::ShippedControllerFile;

ReferenceSpec PaperCircle() {
  ReferenceSpec r;
  r.type = ReferenceType::kCircle;
  r.centre_m = Eigen::Vector3d(0, 0, -0.25);
  r.radius_m = 0.04;
  r.period_s = 8;
  r.turns = 1;
  return r;
}

std::unique_ptr<Controller> Shipped(const std::string& type, const ArmModel& arm) {
  const std::string file = ShippedControllerFile(type);
  return MakeController(type, arm, YAML::LoadFile(file), file);
}

// A closed loop on the cvode plant (true q and q̇, no tip: what a replay gives the controller),
// logged per control step: the time, q, the command and the pressures the controller was given.
TimeSeriesLog ClosedLoopLog(Controller& c, const ArmModel& arm, const Reference& ref, int steps) {
  CvodePlant plant(arm);
  const int nq = arm.nq(), nc = arm.num_chambers();
  TimeSeriesLog log;
  log.source = "closed loop";
  log.time.resize(steps);
  log.q.resize(steps, nq);
  log.p_cmd.resize(steps, nc);
  log.p_meas.resize(steps, nc);
  const double T = c.period();
  ReferencePreview preview;
  preview.points.resize(c.preview_steps() + 1);
  Eigen::VectorXd last = Eigen::VectorXd::Zero(nc);
  for (int k = 0; k < steps; ++k) {
    const double t = k * T;
    Observation obs;
    obs.time_s = t;
    obs.q = plant.q();
    obs.dq = plant.dq();
    obs.chamber_pressures = last;
    if (k == 0) {
      obs.chamber_pressures.setZero();
      c.Reset(obs);
    }
    for (std::size_t j = 0; j < preview.points.size(); ++j) preview.points[j] = ref.At(t + j * T);
    const Command& u = c.Compute(obs, preview);
    log.time[k] = t;
    log.q.row(k) = obs.q.transpose();
    log.p_cmd.row(k) = u.chamber_pressures.transpose();
    log.p_meas.row(k) = obs.chamber_pressures.transpose();
    last = u.chamber_pressures;
    EXPECT_EQ(plant.Step(T, u.chamber_pressures), StepStatus::kOk) << k;
  }
  log.piece_starts = {0};
  return log;
}

TEST(ControllerReplay, AControllersOwnLogGivesBackItsCommandsAndOneRowOffDoesNot) {
  const ArmModel arm = ShippedArm("sopra.yaml");
  const Reference ref(PaperCircle());
  for (const std::string type : {"quasi_static", "robust_mpc"}) {
    SCOPED_TRACE(type);
    auto original = Shipped(type, arm);
    const TimeSeriesLog log = ClosedLoopLog(*original, arm, ref, 90);  // 6 s at 15 Hz
    auto replica = Shipped(type, arm);
    const ControllerReplayResult r = ReplayController(log, *replica, ref);
    ASSERT_EQ(r.time.size(), log.time.size());
    EXPECT_EQ(r.fallbacks, 0);
    ASSERT_GT(r.rms_logged_pa, 5e3);
    // The loop saw the true q̇, the replay the smoothed log's: the MPC's commands agree to a
    // small part of their size; quasi-static ones (no q̇) to rounding.
    const double tolerance = type == "quasi_static" ? 1e-6 * r.rms_logged_pa : 0.02 * r.rms_logged_pa;
    EXPECT_LT(r.rms_difference_all_pa, tolerance);
    for (int j = 0; j < r.correlation.size(); ++j) {
      // A chamber the controller left at one pressure has no correlation (NaN); the RMS covers it.
      const bool varies = r.logged.col(j).maxCoeff() - r.logged.col(j).minCoeff() > 1.0;
      if (varies) EXPECT_GT(r.correlation[j], 0.99) << j;
    }

    // The same log with its commands one row late: the check sees it.
    TimeSeriesLog late = log;
    late.p_cmd.bottomRows(log.time.size() - 1) = log.p_cmd.topRows(log.time.size() - 1);
    auto fresh = Shipped(type, arm);
    const ControllerReplayResult off = ReplayController(late, *fresh, ref);
    EXPECT_GT(off.rms_difference_all_pa, 10 * std::max(r.rms_difference_all_pa, 1.0));
  }
}

TEST(ControllerReplay, StatisticsAreTheTextbookOnes) {
  Eigen::VectorXd a(5), b(5);
  a << 1, 2, 4, 3, 0;
  b << 2, 1, 3, 5, 1;
  // Pearson's r of a and b, by hand: means 2 and 2.4; Σ da db = 7, Σ da² = 10,
  // Σ db² = 11.2.
  EXPECT_NEAR(Correlation(a, b), 7.0 / std::sqrt(10.0 * 11.2), 1e-15);
  EXPECT_NEAR(Correlation(a, 3 * a.array() + 7), 1.0, 1e-15);
  EXPECT_NEAR(Correlation(a, -a), -1.0, 1e-15);
  EXPECT_TRUE(std::isnan(Correlation(a, Eigen::VectorXd::Constant(5, 2.0))));
  EXPECT_TRUE(std::isnan(Correlation(a.head(1), b.head(1))));
}

TEST(ControllerReplay, SegmentsDrivenAlikeAreSeenAsAlike) {
  const ArmModel arm = ShippedArm("sopra.yaml");
  const Reference ref(PaperCircle());
  auto original = Shipped("quasi_static", arm);
  TimeSeriesLog log = ClosedLoopLog(*original, arm, ref, 60);
  // The lab's logs: segment 2's chambers commanded as segment 1's, scaled.
  log.p_cmd.rightCols(3) = 0.9 * log.p_cmd.leftCols(3);
  auto replica = Shipped("quasi_static", arm);
  const ControllerReplayResult r = ReplayController(log, *replica, ref);
  ASSERT_EQ(r.segment_alike_logged.size(), 3);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(r.segment_alike_logged[j], 1.0, 1e-12) << j;
  // The quasi-static inverse on the circle bends the two segments differently.
  EXPECT_LT(r.segment_alike_replica.minCoeff(), 0.99);
}

TEST(ControllerReplay, RefusesLogsWithoutStatesOrCommandsOrTooShort) {
  const ArmModel arm = ShippedArm("sopra.yaml");
  const Reference ref(PaperCircle());
  auto c = Shipped("quasi_static", arm);
  TimeSeriesLog log;
  log.source = "x.csv";
  log.time = Eigen::VectorXd::LinSpaced(10, 0, 0.9);
  log.p_cmd = Eigen::MatrixXd::Zero(10, 6);
  EXPECT_THROW(ReplayController(log, *c, ref), std::invalid_argument);  // no q
  log.q = Eigen::MatrixXd::Zero(10, 4);
  log.p_cmd.resize(0, 0);
  EXPECT_THROW(ReplayController(log, *c, ref), std::invalid_argument);  // no commands
  log.p_cmd = Eigen::MatrixXd::Zero(10, 3);
  EXPECT_THROW(ReplayController(log, *c, ref), std::invalid_argument);  // 3 chambers, not 6
  log.time = log.time.head(2).eval();
  log.q = log.q.topRows(2).eval();
  log.p_cmd = Eigen::MatrixXd::Zero(2, 6);
  EXPECT_THROW(ReplayController(log, *c, ref), std::invalid_argument);  // 2 rows
}

}  // namespace
}  // namespace softmpc
