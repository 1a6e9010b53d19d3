// Failures are reported: a run whose plant failed is counted and named, solves that hit a cap
// and solves longer than the control period are counted whatever the delay model, and logs no
// metrics can be computed from are refused by name.
#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "experiments/metrics.h"
#include "experiments/suite_runner.h"
#include "fakes.h"
#include "test_helpers.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

Scenario FakeCircle() {
  return LoadScenario(testing::TestData("fake_circle.yaml"), testing::SourceResolver());
}

SuiteRunOptions Quiet(bool processes) {
  SuiteRunOptions o;
  o.quiet = true;
  o.processes = processes;
  return o;
}

TEST(Failures, APlantFailureIsCountedAndNamedNotDone) {
  for (bool processes : {true, false}) {
    SCOPED_TRACE(processes ? "processes" : "threads");
    Scenario s = FakeCircle();
    s.plant.options["fail_at_s"] = 1.0;
    const auto runs = SingleRun(s);
    const fs::path out = testing::TempDir(processes ? "p" : "t") / "out";
    const SuiteRunSummary sum = RunSuite(SuiteManifest("x", "x.yaml", runs), runs,
                                         testing::MakeFakeComponents, out, Quiet(processes));
    EXPECT_EQ(sum.failed, 0);  // the run directory is written (its log up to the failure) ...
    EXPECT_EQ(sum.plant_failures, 1);  // ... but it is not a success
    ASSERT_EQ(sum.plant_failure_runs.size(), 1u);
    EXPECT_THAT(sum.plant_failure_runs[0], HasSubstr(runs[0].id));
    EXPECT_THAT(sum.plant_failure_runs[0], HasSubstr("integrator_failure"));
    EXPECT_THAT(sum.plant_failure_runs[0], HasSubstr("of 5 s"));
    const auto metrics =
        nlohmann::json::parse(testing::Slurp(out / "runs" / runs[0].id / "metrics.json"));
    EXPECT_EQ(metrics["plant_failures"], 1);
    EXPECT_THAT(PlantProblem(out / "runs" / runs[0].id), HasSubstr("integrator_failure"));

    // Resuming the finished suite still reports it.
    SuiteRunOptions resume = Quiet(processes);
    resume.existing = ExistingOutput::kResume;
    const SuiteRunSummary again = RunSuite(SuiteManifest("x", "x.yaml", runs), runs,
                                           testing::MakeFakeComponents, out, resume);
    EXPECT_EQ(again.skipped, 1);
    EXPECT_EQ(again.plant_failures, 1);
  }
  // A run that completes has no plant problem.
  const auto ok = SingleRun(FakeCircle());
  const fs::path out = testing::TempDir("ok") / "out";
  const SuiteRunSummary sum =
      RunSuite(SuiteManifest("x", "x.yaml", ok), ok, testing::MakeFakeComponents, out, Quiet(true));
  EXPECT_EQ(sum.plant_failures, 0);
  EXPECT_EQ(PlantProblem(out / "runs" / ok[0].id), "");
}

TEST(Failures, CappedSolvesAndOverrunsAreCountedWithoutADelayModel) {
  Scenario s = FakeCircle();  // 10 Hz: period 100 ms, delay model none
  ASSERT_EQ(s.delay.model, DelayModel::kNone);
  s.controller.options["status"] = "time_limit";
  s.controller.options["solve_ms"] = 150.0;
  RunComponents c = testing::MakeFakeComponents(s);
  const RunResult r = RunClosedLoop(s, c);
  const RunMetrics m = ComputeMetrics(r.log, MetricsOptionsFor(s, c.p_max_pa));
  EXPECT_EQ(m.capped_solves, 50);
  EXPECT_EQ(m.overruns, 50);
  EXPECT_EQ(m.deadline_misses, 0);  // no compute-delay model: nothing was dropped

  Scenario fast = FakeCircle();
  fast.controller.options["solve_ms"] = 99.0;
  RunComponents c2 = testing::MakeFakeComponents(fast);
  const RunMetrics m2 = ComputeMetrics(RunClosedLoop(fast, c2).log, MetricsOptionsFor(fast, 1));
  EXPECT_EQ(m2.capped_solves, 0);
  EXPECT_EQ(m2.overruns, 0);
}

TEST(Failures, LogsWithoutMetricsAreRefusedWithLineAndColumn) {
  Scenario s = FakeCircle();
  RunComponents c = testing::MakeFakeComponents(s);
  const RunLog good = RunClosedLoop(s, c).log;
  EXPECT_NO_THROW(CheckLogForMetrics(good, "log.csv"));
  auto error = [](const RunLog& log) {
    try {
      CheckLogForMetrics(log, "log.csv");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  RunLog empty = good;
  empty.rows.clear();
  EXPECT_THAT(error(empty), HasSubstr("no rows"));
  RunLog nan_tip = good;
  nan_tip.rows[3].tip.y() = NAN;
  EXPECT_THAT(error(nan_tip), HasSubstr("log.csv:5: column tip_y_m"));
  RunLog inf_ref = good;
  inf_ref.rows[0].ref.x() = INFINITY;
  EXPECT_THAT(error(inf_ref), HasSubstr("log.csv:2: column ref_x_m"));
  RunLog backwards = good;
  backwards.rows[7].time_s = backwards.rows[6].time_s;
  EXPECT_THAT(error(backwards), HasSubstr("log.csv:9: column time_s"));
  EXPECT_THAT(error(backwards), HasSubstr("does not increase"));
  // Finite but absurd: 1e308 m squares to ∞ and every metric would be NaN.
  RunLog huge_tip = good;
  huge_tip.rows[10].tip.x() = 1e308;
  EXPECT_THAT(error(huge_tip), HasSubstr("log.csv:12: column tip_x_m"));
  EXPECT_THAT(error(huge_tip), HasSubstr("is not a position"));
  RunLog far_ref = good;
  far_ref.rows[1].ref.z() = -2e3;
  EXPECT_THAT(error(far_ref), HasSubstr("log.csv:3: column ref_z_m"));
  RunLog bad_solve = good;
  bad_solve.rows[2].solve_ms = NAN;
  EXPECT_THAT(error(bad_solve), HasSubstr("column solve_ms"));
}

// A flag or count column with a huge or fractional value was cast to int (undefined for 1e308).
TEST(Failures, LogFlagAndCountColumnsAreCheckedIntegers) {
  Scenario s = FakeCircle();
  RunComponents c = testing::MakeFakeComponents(s);
  const std::string csv = FormatLogCsv(RunClosedLoop(s, c).log);
  const auto header_end = csv.find('\n');
  const auto row_end = csv.find('\n', header_end + 1);
  const std::string header = csv.substr(0, header_end + 1);
  const std::string row = csv.substr(header_end + 1, row_end - header_end - 1);
  const auto last = row.rfind(',');
  for (const std::string bad : {"1e308", "-1", "2.5", "nan"}) {
    SCOPED_TRACE(bad);
    try {
      ParseLogCsv(header + row.substr(0, last + 1) + bad + "\n", "log.csv");
      ADD_FAILURE() << "accepted contacts = " << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_THAT(e.what(), HasSubstr("log.csv:2 column contacts"));
    }
  }
  const auto before_last = row.rfind(',', last - 1);  // deadline_miss
  try {
    ParseLogCsv(header + row.substr(0, before_last + 1) + "7" + row.substr(last) + "\n",
                "log.csv");
    ADD_FAILURE() << "accepted deadline_miss = 7";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("column deadline_miss"));
  }
}

}  // namespace
}  // namespace softmpc
