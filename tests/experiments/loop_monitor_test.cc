// The loop's checks (experiments/loop_monitor.h; the faults themselves: faults_test.cc): every
// injected fault is detected by the detector meant for it, and a fault-free loop whose plant
// differs from the model (valves 1.5× slower, mocap noise, Bullet's non-PCC arm) raises nothing.
// A monitor that never fires fails the first half; one that fires on everything the second.
#include "experiments/loop_monitor.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/json_reader.h"
#include "experiments/components.h"
#include "experiments/faults.h"
#include "experiments/runner.h"
#include "model/kinematics.h"
#include "test_helpers.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

Measurement At(const ArmModel& model, const Eigen::VectorXd& q, double t,
               const Eigen::VectorXd& pressures) {
  ArmData data = model.MakeData();
  Kinematics(model, data, q);
  Measurement m;
  m.time_s = t;
  m.frames.push_back(data.frames[0]);
  for (int s = 0; s < model.num_segments(); ++s)
    m.frames.push_back(data.frames[data.frame_of_segment_end[s]]);
  m.chamber_pressures = pressures;
  return m;
}

Observation Estimate(const Eigen::VectorXd& q, double t) {
  Observation o;
  o.time_s = t;
  o.q = q;
  o.dq = Eigen::VectorXd::Zero(q.size());
  return o;
}

// Each detector on its own, against a plant that is exactly the valve model: a step command
// answered by the modelled lag and dead time raises nothing; a constant 2 kPa bias, a stuck
// chamber, a repeated frame, a NaN frame, a 5 cm tip jump each raise their own flag and only it.
TEST(LoopMonitor, EachDetectorFiresOnItsFaultAndNotOnTheModelledLoop) {
  using namespace detection;
  const ArmModel model = Sopra();
  const ActuatorOptions valves = ActuatorOptions::FromArm(model.params());
  const int nc = model.num_chambers();
  const double T = 1.0 / 15.0;
  const Eigen::VectorXd q = (Eigen::VectorXd(4) << 0.2, -0.1, 0.3, 0.1).finished();

  struct Case {
    const char* name;
    std::uint32_t expect;  // flag expected at some step in [1 s, 3 s); none other anywhere
    int chamber;
  };
  for (const Case& c : {Case{"none", 0u, -1}, Case{"bias", kPressureResidual, 1},
                        Case{"stuck", kPressureResidual, 4}, Case{"repeated", kRepeatedFrames, -1},
                        Case{"nan", kInvalidFrames, -1}, Case{"outlier", kOutlierTip, -1},
                        Case{"stale", kStaleObservation, -1}}) {
    SCOPED_TRACE(c.name);
    const std::string name = c.name;
    LoopMonitor monitor(model, valves);
    Actuator plant_valves(valves);  // the "plant": the same valve model
    Eigen::VectorXd command = Eigen::VectorXd::Constant(nc, 10e3);
    plant_valves.Reset(0, command);
    monitor.Reset(At(model, q, 0, command), command);
    std::uint32_t seen = 0, seen_outside = 0;
    double t_prev = 0;
    for (int k = 0; k < 60; ++k) {
      const double t = k * T;
      if (k > 0) plant_valves.Advance(t_prev, t);
      t_prev = t;
      const bool active = t >= 1.0 && t < 3.0;
      Eigen::VectorXd p = plant_valves.pressure();
      if (active && name == "bias") p[1] += 2000;
      Measurement m = At(model, q, t, p);
      double t_obs = t;
      if (active && name == "repeated") m.time_s = 1.0 - T;  // held frame
      if (active && name == "stale") t_obs = 1.0 - T;
      if (active && name == "nan") m.frames[1].translation().setConstant(NAN);
      if (active && k % 10 == 0 && name == "outlier")
        m.frames.back().translation().x() += 0.05;
      const std::uint32_t f = monitor.Check(m, Estimate(q, t_obs));
      if (f & kPressureResidual) {
        EXPECT_EQ(monitor.pressure_chambers(), std::uint64_t{1} << c.chamber) << "t = " << t;
      }
      (active ? seen : seen_outside) |= f;
      // Steps of 8 kPa every 0.5 s: the modelled lag and dead time follow them.
      if (k % 8 == 0) command.setConstant(10e3 + 8e3 * ((k / 8) % 3));
      Eigen::VectorXd applied = command;
      if (name == "stuck" && t >= 1.0 - 1e-9)
        applied[4] = plant_valves.pressure()[4];  // chamber 4 no longer follows
      plant_valves.Command(t, applied);
      monitor.Commanded(t, command);
    }
    EXPECT_EQ(seen, c.expect);
    // A stuck valve stays stuck; everything else is over after 3 s (the filters recover).
    if (name != "stuck") {
      EXPECT_EQ(seen_outside & ~kPressureResidual, 0u);
    }
    if (name != "stuck" && name != "bias") {
      EXPECT_EQ(seen_outside, 0u);
    }
  }
}

// The paper circle with every fault of config/scenarios/faults.yaml, all three controllers, CVODE:
// each fault detected by its own detector, and no detection that no active fault explains.
TEST(LoopMonitor, EveryInjectedFaultIsDetectedInTheClosedLoopAndNothingElse) {
  const Scenario base =
      LoadScenario(SOFTMPC_SOURCE_DIR "/config/scenarios/faults.yaml", testing::SourceResolver());
  for (const char* controller : {"robust_mpc", "pressure_mpc", "quasi_static"}) {
    SCOPED_TRACE(controller);
    Scenario s = base;
    s.controller.type = s.controller.name = controller;
    RunComponents c = DefaultComponentFactory()(s);
    const RunResult r = RunClosedLoop(s, c);
    ASSERT_EQ(r.plant_status, "ok");
    const FaultDetections d =
        AccountDetections(s.faults, s.control_period_s(), r.detections, r.detection_chambers);
    ASSERT_EQ(d.detected_steps.size(), s.faults.size());
    for (std::size_t i = 0; i < s.faults.size(); ++i)
      EXPECT_GT(d.detected_steps[i], 0) << FaultTypeName(s.faults[i].type);
    EXPECT_EQ(d.false_detections, 0);
  }
}

// No faults, the plant off the model (valves 1.5× and 0.7×, mocap noise) or Bullet: two laps of
// the reachable circle and not one detection.
TEST(LoopMonitor, NoFalseAlarmOnAFaultFreeLoopOffTheModel) {
  Scenario base = LoadScenario(SOFTMPC_SOURCE_DIR "/config/scenarios/robust_circle_reachable.yaml",
                               testing::SourceResolver());
  struct Plant {
    const char* type;
    nlohmann::json options;
  };
  const nlohmann::json noise = {{"position_noise_m", 0.0005}, {"rotation_noise_rad", 0.002}};
  for (const Plant& p : {Plant{"cvode", {{"valves", {{"scale", 1.5}}}, {"sensor", noise}}},
                         Plant{"cvode", {{"valves", {{"scale", 0.7}}}}},
                         Plant{"bullet", {{"valves", {{"scale", 1.5}}}}}}) {
    for (const char* controller : {"robust_mpc", "quasi_static"}) {
      SCOPED_TRACE(std::string(p.type) + " " + p.options.dump() + " " + controller);
      Scenario s = base;
      s.plant.type = s.plant.name = p.type;
      s.plant.options = p.options;
      s.controller.type = s.controller.name = controller;
      RunComponents c = DefaultComponentFactory()(s);
      const RunResult r = RunClosedLoop(s, c);
      ASSERT_EQ(r.plant_status, "ok");
      ASSERT_EQ(r.detections.size(), r.log.rows.size());
      const FaultDetections d = AccountDetections({}, s.control_period_s(), r.detections,
                                                  r.detection_chambers);
      EXPECT_EQ(d.false_detections, 0);
      for (int b = 0; b < detection::kCount; ++b)
        EXPECT_EQ(d.per_detector[b], 0) << detection::Name(b);
    }
  }
}

// The thresholds come from the scenario's `monitor:`: read, bounded at their key, written back
// (and absent from the resolved scenario when they are the defaults, so old hashes hold).
TEST(LoopMonitor, ThresholdsAreScenarioOptionsCheckedAtTheirKey) {
  const std::string file = SOFTMPC_SOURCE_DIR "/config/scenarios/faults.yaml";
  nlohmann::json doc = LoadYamlFileAsJson(file);
  EXPECT_FALSE(ScenarioToJson(ParseScenario(doc, file, testing::SourceResolver())).contains("monitor"));
  doc["monitor"] = {{"pressure_floor_pa", 2500.0}, {"outlier_gate_m", 0.05}};
  const Scenario s = ParseScenario(doc, file, testing::SourceResolver());
  EXPECT_EQ(s.monitor.pressure_floor_pa, 2500.0);
  EXPECT_EQ(s.monitor.outlier_gate_m, 0.05);
  EXPECT_EQ(s.monitor.pressure_filter_s, LoopMonitorOptions().pressure_filter_s);
  const Scenario back = ParseScenario(ScenarioToJson(s), file, testing::SourceResolver());
  EXPECT_EQ(back.monitor.pressure_floor_pa, 2500.0);
  for (const auto& [key, value, why] :
       std::vector<std::tuple<std::string, double, std::string>>{
           {"outlier_gate_m", 0.0, "> 0"}, {"pressure_floor_pa", 1e9, "at most"},
           {"pressure_lag_margin", -1.0, ">= 0"}}) {
    nlohmann::json bad = LoadYamlFileAsJson(file);
    bad["monitor"] = {{key, value}};
    try {
      ParseScenario(bad, file, testing::SourceResolver());
      ADD_FAILURE() << key;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.key(), "monitor." + key);
      EXPECT_THAT(e.why(), ::testing::HasSubstr(why)) << e.what();
    }
  }
  nlohmann::json unknown = LoadYamlFileAsJson(file);
  unknown["monitor"] = {{"gate", 0.1}};
  EXPECT_THROW(ParseScenario(unknown, file, testing::SourceResolver()), ConfigError);
}

}  // namespace
}  // namespace softmpc
