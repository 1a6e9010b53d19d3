#include <gtest/gtest.h>

#include "experiments/metrics.h"
#include "experiments/runner.h"
#include "fakes.h"
#include "test_helpers.h"

namespace softmpc {
namespace {

using testing::FakeController;
using testing::FakePlant;
using testing::MakeFakeComponents;

Scenario FakeScenario() {
  return LoadScenario(testing::TestData("fake_circle.yaml"), testing::SourceResolver());
}

TEST(Runner, SamplesAtTheControlRateAndIntegratesAtThePlantStep) {
  Scenario s = FakeScenario();
  s.plant_step_s = 0.03;  // 0.1 s period → 4 equal steps of 0.025 s
  RunComponents c = MakeFakeComponents(s);
  auto* plant = static_cast<FakePlant*>(c.plant.get());
  const RunResult r = RunClosedLoop(s, c);
  ASSERT_EQ(r.log.rows.size(), 50u);  // 5 s at 10 Hz
  EXPECT_EQ(r.log.nq, 2);
  EXPECT_EQ(r.log.num_chambers, 3);
  ASSERT_EQ(plant->steps.size(), 50u * 4);
  for (std::size_t i = 0; i < plant->steps.size(); ++i) {
    EXPECT_NEAR(plant->steps[i].dt, 0.025, 1e-12);
    // Sample and hold: the command of row k acts on all four steps of its period.
    const LogRow& row = r.log.rows[i / 4];
    EXPECT_TRUE(plant->steps[i].p.isApprox(row.p_cmd)) << i;
  }
  for (std::size_t k = 0; k < r.log.rows.size(); ++k) {
    EXPECT_NEAR(r.log.rows[k].time_s, 0.1 * k, 1e-12);
    EXPECT_EQ(r.log.rows[k].status, "solved");
    EXPECT_DOUBLE_EQ(r.log.rows[k].solve_ms, 1);
  }
  // Reference preview: the log holds r(t_k); the controller gets r(t_k + j T), j = 0 … N, one
  // period apart and starting at t_k (a preview shifted by a step fails here).
  const Reference ref(s.reference);
  EXPECT_TRUE(r.log.rows[10].ref.isApprox(ref.At(1.0)));
  const auto* controller = static_cast<FakeController*>(c.controller.get());
  ASSERT_EQ(controller->previews.size(), r.log.rows.size());
  for (std::size_t k = 0; k < controller->previews.size(); ++k) {
    const auto& preview = controller->previews[k];
    ASSERT_EQ(preview.size(), static_cast<std::size_t>(controller->horizon() + 1));
    for (std::size_t j = 0; j < preview.size(); ++j)
      EXPECT_LT((preview[j] - ref.At(0.1 * (k + j))).norm(), 1e-12) << k << " " << j;
    EXPECT_EQ(preview[0], r.log.rows[k].ref);
  }
}

TEST(Runner, FixedDelayHoldsThePreviousCommandUntilItActs) {
  Scenario s = FakeScenario();
  s.plant_step_s = 0.05;
  s.delay = {DelayModel::kFixed, 0.02};
  RunComponents c = MakeFakeComponents(s);
  auto* plant = static_cast<FakePlant*>(c.plant.get());
  const RunResult r = RunClosedLoop(s, c);
  // Per period: [0, 0.02) with the old command, then [0.02, 0.1) split into two 0.04 s steps.
  ASSERT_EQ(plant->steps.size(), 50u * 3);
  for (int k = 1; k < 50; ++k) {
    EXPECT_NEAR(plant->steps[3 * k].dt, 0.02, 1e-12);
    EXPECT_NEAR(plant->steps[3 * k + 1].dt, 0.04, 1e-12);
    EXPECT_TRUE(plant->steps[3 * k].p.isApprox(r.log.rows[k - 1].p_cmd));
    EXPECT_TRUE(plant->steps[3 * k + 1].p.isApprox(r.log.rows[k].p_cmd));
  }
  EXPECT_EQ(ComputeMetrics(r.log, MetricsOptionsFor(s, c.p_max_pa)).deadline_misses, 0);
}

TEST(Runner, MeasuredSolveLongerThanThePeriodIsADeadlineMiss) {
  Scenario s = FakeScenario();
  s.delay = {DelayModel::kMeasured, 0};
  s.controller.options["solve_ms"] = 150;  // period is 100 ms
  RunComponents c = MakeFakeComponents(s);
  auto* plant = static_cast<FakePlant*>(c.plant.get());
  const RunResult r = RunClosedLoop(s, c);
  const RunMetrics m = ComputeMetrics(r.log, MetricsOptionsFor(s, c.p_max_pa));
  EXPECT_EQ(m.deadline_misses, 50);
  // Every command was dropped: the plant only ever saw the initial (zero) pressures.
  for (const auto& st : plant->steps) EXPECT_TRUE(st.p.isZero());

  s.controller.options["solve_ms"] = 40;  // acts 40 ms late, no miss
  RunComponents c2 = MakeFakeComponents(s);
  auto* plant2 = static_cast<FakePlant*>(c2.plant.get());
  const RunResult r2 = RunClosedLoop(s, c2);
  EXPECT_EQ(ComputeMetrics(r2.log, MetricsOptionsFor(s, c2.p_max_pa)).deadline_misses, 0);
  EXPECT_NEAR(plant2->steps[10 * 10].t, 1.0, 1e-12);  // 10 steps per period: 4 before, 6 after
  EXPECT_TRUE(plant2->steps[10 * 10 + 3].p.isApprox(r2.log.rows[9].p_cmd));
  EXPECT_TRUE(plant2->steps[10 * 10 + 4].p.isApprox(r2.log.rows[10].p_cmd));
}

TEST(Runner, NonFiniteCommandIsNeverSentAndCounts) {
  Scenario s = FakeScenario();
  s.controller.options["bad_every"] = 5;
  s.controller.options["fallback_every"] = 7;
  RunComponents c = MakeFakeComponents(s);
  auto* plant = static_cast<FakePlant*>(c.plant.get());
  const RunResult r = RunClosedLoop(s, c);
  // What reached the plant, before its own checks: the controller's NaN never does.
  ASSERT_GE(plant->received.size(), 50u);
  for (const auto& p : plant->received) EXPECT_TRUE(p.allFinite());
  EXPECT_EQ(plant->received.size(), plant->steps.size());  // so the plant rejected nothing
  const RunMetrics m = ComputeMetrics(r.log, MetricsOptionsFor(s, c.p_max_pa));
  EXPECT_EQ(m.limit_violations, 10);  // steps 5, 10, ..., 50
  EXPECT_EQ(m.fallbacks, 7);          // steps 7, 14, ..., 49
}

TEST(Runner, SameSeedGivesByteIdenticalCsvAndAnotherSeedDoesNot) {
  Scenario s = FakeScenario();
  auto run = [](const Scenario& sc) {
    RunComponents c = MakeFakeComponents(sc);
    return FormatLogCsv(RunClosedLoop(sc, c).log);
  };
  const std::string a = run(s), b = run(s);
  EXPECT_EQ(a, b);
  s.seed = 4;
  EXPECT_NE(run(s), a);
  // And the CSV reads back to the same text.
  EXPECT_EQ(FormatLogCsv(ParseLogCsv(a, "a.csv")), a);
}

TEST(Runner, CsvHeaderHasUnitsInEveryName) {
  const auto cols = LogColumns(2, 3);
  const std::vector<std::string> expected = {
      "time_s",    "ref_x_m",   "ref_y_m",       "ref_z_m",    "tip_x_m",    "tip_y_m",
      "tip_z_m",   "q0_rad",    "q1_rad",        "dq0_radps",  "dq1_radps",  "p_cmd0_Pa",
      "p_cmd1_Pa", "p_cmd2_Pa", "p_meas0_Pa",    "p_meas1_Pa", "p_meas2_Pa", "solve_ms",
      "status",    "fallback",  "deadline_miss", "contacts"};
  EXPECT_EQ(cols, expected);
}

TEST(Runner, ContactsAreLoggedPerControlInterval) {
  Scenario s = FakeScenario();
  // An obstacle sitting on the path: the fake plant reports contacts there.
  s.obstacles = {MakeSphere({0, 0.05, -0.25}, 0.02)};
  RunComponents c = MakeFakeComponents(s);
  const RunResult r = RunClosedLoop(s, c);
  const RunMetrics m = ComputeMetrics(r.log, MetricsOptionsFor(s, c.p_max_pa));
  EXPECT_GT(m.contacts, 0);
  EXPECT_GT(m.obstacle_hits, 0);
  EXPECT_LT(m.min_clearance_m, 0);
}

}  // namespace
}  // namespace softmpc
