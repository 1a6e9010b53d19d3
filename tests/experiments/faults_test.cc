// Fault injection (experiments/faults.h; the loop's checks are in loop_monitor_test.cc): the scenario's
// `faults:` are parsed strictly, and the runner applies each one where it belongs: between the
// plant and the estimator (frames, pressures, a held estimate) and between the command and the
// plant (stuck and leaking valves), counting the steps each was active.
#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/json_reader.h"
#include "experiments/runner.h"
#include "fakes.h"
#include "test_helpers.h"

namespace softmpc {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

json FakeCircleDoc() {
  json doc = LoadYamlFileAsJson(testing::TestData("fake_circle.yaml"));
  doc["plant"]["options"]["noise_m"] = 0.0;
  return doc;
}

Scenario WithFaults(const std::string& faults_yaml) {
  json doc = FakeCircleDoc();
  doc["faults"] = YamlToJson(YAML::Load(faults_yaml));
  return ParseScenario(doc, "faults.yaml", testing::SourceResolver());
}

// The truth estimator, recording what it was given.
class RecordingEstimator final : public Estimator {
 public:
  void Reset(const Measurement& first) override { inner_.Reset(first); }
  const Observation& Update(const Measurement& m) override {
    tips.push_back(m.frames.back().translation());
    pressures.push_back(m.chamber_pressures);
    times.push_back(m.time_s);
    return inner_.Update(m);
  }
  std::string name() const override { return "recording"; }
  std::vector<Eigen::Vector3d> tips;
  std::vector<Eigen::VectorXd> pressures;
  std::vector<double> times;

 private:
  TruthEstimator inner_;
};

struct FaultRun {
  RunResult result;
  RecordingEstimator* estimator = nullptr;
  testing::FakePlant* plant = nullptr;
  RunComponents c;
};

FaultRun RunWith(const Scenario& s) {
  FaultRun r;
  r.c = testing::MakeFakeComponents(s);
  auto est = std::make_unique<RecordingEstimator>();
  r.estimator = est.get();
  r.c.estimator = std::move(est);
  r.plant = static_cast<testing::FakePlant*>(r.c.plant.get());
  r.result = RunClosedLoop(s, r.c);
  return r;
}

bool In(double t, double a, double b) { return t >= a - 1e-9 && t < b - 1e-9; }

TEST(Faults, ParsedStrictlyAndWrittenBack) {
  const Scenario s = WithFaults(R"([
      {type: mocap_dropout, start_s: 1, duration_s: 0.5},
      {type: nan_frames, start_s: 2, duration_s: 0.2},
      {type: outlier_frames, start_s: 3, duration_s: 0.1, offset_m: 0.05},
      {type: stale_estimator, start_s: 1, duration_s: 0.3},
      {type: stuck_valve, chamber: 0, start_s: 1},
      {type: leaking_valve, chamber: 2, leak_fraction: 0.3},
      {type: pressure_bias, chamber: 1, bias_pa: 2000}])");
  ASSERT_EQ(s.faults.size(), 7u);
  EXPECT_EQ(s.faults[4].chamber, 0);
  EXPECT_TRUE(std::isinf(s.faults[4].duration_s));
  const json j = ScenarioToJson(s);
  EXPECT_EQ(ScenarioToJson(ParseScenario(j, "meta.json", nullptr, false)), j);
  // No faults: the document is unchanged (no "faults" key, same hash as before).
  EXPECT_FALSE(ScenarioToJson(ParseScenario(FakeCircleDoc(), "x.yaml", testing::SourceResolver()))
                   .contains("faults"));
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"[{type: gremlins}]", "faults[0].type"},
      {"[{type: stuck_valve}]", "faults[0].chamber"},
      {"[{type: leaking_valve, chamber: 1, leak_fraction: 2}]", "faults[0].leak_fraction"},
      {"[{type: nan_frames, offset_m: 1}]", "faults[0].offset_m"},
      {"[{type: nan_frames, duration_s: -1}]", "faults[0].duration_s"},
      {"[{type: pressure_bias, chamber: 0, bias_pa: 1.0e9}]", "faults[0].bias_pa"},
      {"{type: nan_frames}", "faults"},
  };
  for (const auto& [yaml, key] : bad) {
    SCOPED_TRACE(yaml);
    try {
      WithFaults(yaml);
      ADD_FAILURE() << "accepted";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.file(), "faults.yaml");
      EXPECT_EQ(e.key(), key);
    }
  }
}

TEST(Faults, SensorFaultsReachTheEstimatorNotTheLoggedTip) {
  const Scenario s = WithFaults(R"([
      {type: nan_frames, start_s: 1, duration_s: 0.5},
      {type: mocap_dropout, start_s: 2, duration_s: 0.5},
      {type: outlier_frames, start_s: 3, duration_s: 0.3, offset_m: 0.05},
      {type: pressure_bias, chamber: 1, start_s: 4, bias_pa: 2000}])");
  const FaultRun r = RunWith(s);
  const auto& e = *r.estimator;
  ASSERT_EQ(e.tips.size(), r.result.log.rows.size());
  for (std::size_t k = 0; k < e.tips.size(); ++k) {
    const double t = r.result.log.rows[k].time_s;
    const Eigen::Vector3d true_tip = r.result.log.rows[k].tip;
    SCOPED_TRACE(t);
    EXPECT_TRUE(true_tip.allFinite());  // the log keeps the true tip
    if (In(t, 1, 1.5)) {
      EXPECT_TRUE(e.tips[k].array().isNaN().all());
    } else if (In(t, 2, 2.5)) {
      EXPECT_EQ(e.tips[k], e.tips[k - 1]);  // no new frame
    } else if (In(t, 3, 3.3)) {
      EXPECT_NEAR(e.tips[k].x() - true_tip.x(), 0.05, 1e-12);
    } else {
      EXPECT_NEAR((e.tips[k] - true_tip).norm(), 0, 1e-12);
    }
    // The bias is in what the sensors reported (and logged as p_meas), on chamber 1 only: the
    // fake plant's true pressure is the last one applied to it.
    if (k > 0) {
      Eigen::Vector3d true_p = Eigen::Vector3d::Zero();
      for (const auto& step : r.plant->steps) {
        if (step.t + step.dt <= t + 1e-9) true_p = step.p;
      }
      const double bias = In(t, 4, 1e9) ? 2000 : 0;
      EXPECT_NEAR(e.pressures[k][1] - true_p[1], bias, 1e-9);
      EXPECT_NEAR(e.pressures[k][0] - true_p[0], 0, 1e-9);
      EXPECT_NEAR(r.result.log.rows[k].p_meas[1], e.pressures[k][1], 1e-12);
    }
  }
  EXPECT_EQ(r.result.fault_active_steps, (std::vector<long>{5, 5, 3, 10}));
}

TEST(Faults, StaleEstimatorHoldsTheEstimateAndValveFaultsChangeWhatIsApplied) {
  const Scenario s = WithFaults(R"([
      {type: stale_estimator, start_s: 1, duration_s: 0.5},
      {type: stuck_valve, chamber: 0, start_s: 2, duration_s: 1},
      {type: leaking_valve, chamber: 2, start_s: 3, leak_fraction: 0.25}])");
  const FaultRun r = RunWith(s);
  // 50 steps, 5 of them stale: the estimator is updated 45 times (plus its reset).
  EXPECT_EQ(r.estimator->times.size(), 45u);
  for (double t : r.estimator->times) EXPECT_FALSE(In(t, 1, 1.5)) << t;
  // The plant got the commanded pressures except chamber 0 stuck over [2, 3) and chamber 2
  // at 75 % from 3 s on.
  double stuck = NAN;
  for (const auto& step : r.plant->steps) {
    const double t = step.t;
    const auto& rows = r.result.log.rows;
    const std::size_t k = static_cast<std::size_t>(std::floor(t * 10 + 1e-9));
    const Eigen::Vector3d cmd = rows[k].p_cmd;
    if (In(t, 2, 3)) {
      if (std::isnan(stuck)) stuck = step.p[0];
      EXPECT_EQ(step.p[0], stuck) << t;
    } else {
      EXPECT_NEAR(step.p[0], cmd[0], 1e-9) << t;
    }
    EXPECT_NEAR(step.p[2], In(t, 3, 1e9) ? 0.75 * cmd[2] : cmd[2], 1e-9) << t;
  }
  EXPECT_EQ(r.result.fault_active_steps, (std::vector<long>{5, 10, 20}));
}

TEST(Faults, AChamberTheArmDoesNotHaveIsAConfigError) {
  const Scenario s = WithFaults("[{type: stuck_valve, chamber: 5}]");  // the fake has 3
  RunComponents c = testing::MakeFakeComponents(s);
  try {
    RunClosedLoop(s, c);
    ADD_FAILURE() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "faults[0].chamber");
    EXPECT_THAT(e.why(), HasSubstr("3 chambers"));
  }
}

}  // namespace
}  // namespace softmpc
