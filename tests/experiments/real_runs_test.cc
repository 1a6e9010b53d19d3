// Closed loops with the real plants and controllers: reproducibility, and the paper's claims
// as properties of our own runs (short versions of the paper's figures).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <sstream>

#include "experiments/components.h"
#include "experiments/metrics.h"
#include "experiments/reference.h"
#include "experiments/runner.h"
#include "test_helpers.h"

namespace softmpc {
namespace {

Scenario Short() {
  return LoadScenario(testing::TestData("short_circle.yaml"), testing::SourceResolver());
}

RunResult RunReal(const Scenario& s, RunMetrics* metrics = nullptr) {
  RunComponents c = DefaultComponentFactory()(s);
  RunResult r = RunClosedLoop(s, c);
  if (metrics) *metrics = ComputeMetrics(r.log, MetricsOptionsFor(s, c.p_max_pa));
  return r;
}

// The CSV without its solve_ms column (wall-clock time, the one thing that may differ).
std::string WithoutSolveTime(const RunLog& log) {
  const auto cols = LogColumns(log.nq, log.num_chambers);
  const auto skip = std::find(cols.begin(), cols.end(), "solve_ms") - cols.begin();
  std::stringstream in(FormatLogCsv(log));
  std::string line, out;
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    std::string f;
    for (long i = 0; std::getline(fields, f, ','); ++i) {
      if (i != skip) out += f + ",";
    }
    out += "\n";
  }
  return out;
}

// The narrow hole (config/scenarios/narrow_hole.yaml), its first lap on CVODE: soft_mpc on the
// joint set keeps the whole arm off the plate and tracks; pressure_mpc, free to bend the upper
// segment, puts it through the plate. (The paper figure narrow_hole: two laps, both plants.)
TEST(RealRuns, SoftMpcTracksThroughTheNarrowHoleAndTheUnconstrainedMpcHitsThePlate) {
  Scenario s =
      LoadScenario(SOFTMPC_SOURCE_DIR "/config/scenarios/narrow_hole.yaml", testing::SourceResolver());
  s.duration_s = 10.0;
  RunMetrics soft, free;
  ASSERT_EQ(RunReal(s, &soft).plant_status, "ok");
  s.controller.type = s.controller.name = "pressure_mpc";
  ASSERT_EQ(RunReal(s, &free).plant_status, "ok");
  std::cout << "[ measured ] narrow hole: soft_mpc RMSE " << soft.rmse_m * 1e3 << " mm, clearance "
            << soft.min_arm_clearance_m * 1e3 << " mm; pressure_mpc RMSE " << free.rmse_m * 1e3
            << " mm, clearance " << free.min_arm_clearance_m * 1e3 << " mm\n";
  EXPECT_GE(soft.min_arm_clearance_m, 0.0);
  EXPECT_EQ(soft.arm_obstacle_hits, 0);
  EXPECT_LT(soft.rmse_m, 0.005);
  EXPECT_EQ(soft.limit_violations, 0);
  EXPECT_LT(free.min_arm_clearance_m, 0.0);
  EXPECT_GT(free.arm_obstacle_hits, 0);
}

// soft_mpc on the circle with one obstacle (config/scenarios/circle_obstacle.yaml): the run starts
// at r(0), and the joint set is built to contain that configuration (the scenario's
// joint_set.start_q_rad). Built around the straight arm instead, the box leaves the start outside
// it: the plan pulls against the soft rows from the first step and the tip zig-zags along the
// box's faces for the whole run. Smoothness: the median of the logged tip's second difference
// (a smooth circle at 15 Hz: 0.18 mm; a zig-zag: millimetres at every sample).
TEST(RealRuns, SoftMpcsJointSetContainsTheStartAndTheTipFollowsItSmoothly) {
  Scenario s = LoadScenario(SOFTMPC_SOURCE_DIR "/config/scenarios/circle_obstacle.yaml",
                            testing::SourceResolver());
  s.controller.type = s.controller.name = "soft_mpc";
  s.duration_s = 8.0;
  auto roughness = [&](bool straight_start) {
    if (straight_start) s.controller.options["joint_set"]["start_q_rad"] = {0.0, 0.0, 0.0, 0.0};
    RunMetrics m;
    const RunResult r = RunReal(s, &m);
    EXPECT_EQ(r.plant_status, "ok");
    EXPECT_GE(m.min_arm_clearance_m, 0.0) << "straight start " << straight_start;
    std::vector<double> d2;
    for (std::size_t k = 2; k < r.log.rows.size(); ++k)
      d2.push_back((r.log.rows[k].tip - 2 * r.log.rows[k - 1].tip + r.log.rows[k - 2].tip).norm());
    if (d2.empty()) return 0.0;
    std::nth_element(d2.begin(), d2.begin() + d2.size() / 2, d2.end());
    return d2[d2.size() / 2];
  };
  const double from_start = roughness(false), from_straight = roughness(true);
  std::cout << "[ measured ] soft_mpc tip second difference, median: " << from_start * 1e3
            << " mm with the set around the start, " << from_straight * 1e3
            << " mm around the straight arm\n";
  EXPECT_LT(from_start, 0.3e-3);
  EXPECT_GT(from_straight, 3 * from_start);
}

TEST(RealRuns, SameSeedSameLogOnBothPlants) {
  for (const char* plant : {"cvode", "bullet"}) {
    SCOPED_TRACE(plant);
    Scenario s = Short();
    s.plant.type = s.plant.name = plant;
    s.plant.options = {{"sensor", {{"position_noise_m", 0.001}}}};
    s.duration_s = 1.0;
    const RunResult a = RunReal(s), b = RunReal(s);
    ASSERT_EQ(a.plant_status, "ok");
    EXPECT_EQ(WithoutSolveTime(a.log), WithoutSolveTime(b.log));
    s.seed = 6;
    EXPECT_NE(WithoutSolveTime(RunReal(s).log), WithoutSolveTime(a.log));
  }
}

// Every controller family on the real CVODE plant, with `initial: at_reference`: the first logged
// tip is r(0) to the IK's tolerance (1 µm; 10 µm allows for the mocap frame's rounding), no limit
// violation, no fallback.
TEST(RealRuns, CommandsStayInsideTheLimitsAndStartAtTheReference) {
  for (const char* type : {"quasi_static", "robust_mpc", "pressure_mpc"}) {
    SCOPED_TRACE(type);
    Scenario s = Short();
    s.controller.type = s.controller.name = type;
    RunMetrics m;
    const RunResult r = RunReal(s, &m);
    ASSERT_EQ(r.plant_status, "ok");
    EXPECT_EQ(m.limit_violations, 0);
    EXPECT_EQ(m.fallbacks, 0);
    EXPECT_LT((r.log.rows[0].tip - r.log.rows[0].ref).norm(), 1e-5);
  }
}

// "Statically holding r(0)": the initial state and command are a rest state of the plant. Held
// for a second with nothing controlling it, the arm does not move (it would sag by centimetres
// with the pressures off, and drift by millimetres with the static pressure of a wrong q).
TEST(RealRuns, TheInitialStateIsAStaticEquilibriumAtTheReference) {
  for (const char* plant : {"cvode", "bullet"}) {
    SCOPED_TRACE(plant);
    Scenario s = Short();
    s.plant.type = s.plant.name = plant;
    s.plant.options = nlohmann::json::object();
    RunComponents c = DefaultComponentFactory()(s);
    c.plant->Reset(c.initial);
    const Eigen::Vector3d start = c.plant->Measure().frames.back().translation();
    const Eigen::Vector3d r0 = Reference(s.reference).At(0);
    // Bullet's links are the chords of the PCC arcs: its tip starts 0.1 mm off the arc's.
    const bool cvode = std::string(plant) == "cvode";
    EXPECT_LT((start - r0).norm(), cvode ? 1e-5 : 2e-4);
    for (int k = 0; k < 50; ++k) ASSERT_EQ(c.plant->Step(0.02, c.initial_command), StepStatus::kOk);
    const Eigen::Vector3d end = c.plant->Measure().frames.back().translation();
    for (int k = 0; k < 25; ++k) ASSERT_EQ(c.plant->Step(0.02, c.initial_command), StepStatus::kOk);
    const Eigen::Vector3d later = c.plant->Measure().frames.back().translation();
    // CVODE is the controller's model: exact to the integrator's tolerance. Bullet is not a PCC
    // arm (8 rigid links per segment): under the PCC static pressure it sags to its own
    // equilibrium (measured 7.7 mm away after 1 s, the offset the MPC's tip-offset estimate
    // removes) and settles there (0.3 mm more in the next 0.5 s).
    if (cvode) {
      EXPECT_LT((end - start).norm(), 1e-6);
      EXPECT_LT((later - end).norm(), 1e-7);
    } else {
      EXPECT_LT((end - start).norm(), 1e-2);
      EXPECT_LT((later - end).norm(), 0.1 * (end - start).norm());
    }
  }
}

// A plant whose arm file splits the segments into other sections than the controllers' model
// (the underactuated SoPrA under the one-section model): the model's q is spread equally over
// the plant's sections, the same arc, so the plant starts with its tip on r(0); a run completes
// and the model sees the plant through its own coordinates.
TEST(RealRuns, APlantWithOtherSectionsStartsOnTheSameArcs) {
  for (const char* plant : {"cvode", "bullet"}) {
    SCOPED_TRACE(plant);
    Scenario s = Short();
    s.plant.type = s.plant.name = plant;
    s.plant.options = {
        {"mismatch",
         {{"arm_file", testing::SourceDir() + "/config/arms/sopra_underactuated.yaml"}}}};
    s.duration_s = 1.0;
    RunComponents c = DefaultComponentFactory()(s);
    c.plant->Reset(c.initial);
    const Eigen::Vector3d start = c.plant->Measure().frames.back().translation();
    const Eigen::Vector3d r0 = Reference(s.reference).At(0);
    EXPECT_LT((start - r0).norm(), std::string(plant) == "cvode" ? 1e-5 : 2e-4);
    RunMetrics m;
    const RunResult r = RunReal(s, &m);
    ASSERT_EQ(r.plant_status, "ok");
    EXPECT_EQ(r.log.nq, 4);
    EXPECT_EQ(m.limit_violations, 0);
  }
  // A plant arm of another number of segments is refused, naming the key.
  Scenario s = Short();
  const std::string three = (testing::TempDir("three_segments") / "arm.yaml").string();
  {
    ArmParams p = LoadArmParams(testing::SourceDir() + "/config/arms/sopra.yaml");
    p.segments.push_back(p.segments.back());
    p.valves.assign(9, p.valves[0]);
    SaveArmParams(p, three);
  }
  s.plant.options = {{"mismatch", {{"arm_file", three}}}};
  try {
    DefaultComponentFactory()(s);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "plant.options.mismatch.arm_file");
    EXPECT_THAT(e.what(), ::testing::HasSubstr("3 segments"));
  }
}

Scenario PaperScenario(const std::string& name, const std::string& controller, bool ideal_valves) {
  Scenario s = LoadScenario(testing::SourceDir() + "/config/scenarios/" + name + ".yaml",
                            testing::SourceResolver());
  s.controller.type = s.controller.name = controller;
  s.controller.options = nlohmann::json::object();
  // The paper's simulation: ideal valves in the plant and in the controller's model (the figure's
  // cvode_ideal_valves plant, config/suites/paper_circle.yaml).
  if (ideal_valves) s.arm_file = testing::SourceDir() + "/config/arms/sopra_ideal_valves.yaml";
  return s;
}

// Paper: "[quasi-static] needs double the time of our MPC to follow the same trajectory, while
// running at the same rate". As a property: MPC RMSE ≤ ½ quasi-static RMSE on the default circle
// at the same rate (15 Hz) and period (10 s), one lap, on CVODE — robust_mpc in the paper's
// simulation setting (ideal valves, in the plant and the controller's model alike), and both MPCs
// with the arm file's valve lag and dead time, which each models in its own way (robust_mpc as a dead
// time, pressure_mpc as pressure states behind one).
TEST(PaperClaims, CircleMpcRmseAtMostHalfTheQuasiStatic) {
  const std::pair<const char*, bool> cases[] = {
      {"robust_mpc", true}, {"robust_mpc", false}, {"pressure_mpc", false}};
  for (const auto& [type, ideal] : cases) {
    const std::string mpc_type = type;
    SCOPED_TRACE(mpc_type + (ideal ? ", ideal valves" : ", fitted valves"));
    Scenario s = PaperScenario("circle", mpc_type, ideal);
    s.reference.turns = 1;
    s.duration_s = 11;
    RunMetrics mpc, qs;
    RunReal(s, &mpc);
    s.controller.type = s.controller.name = "quasi_static";
    s.controller.options = nlohmann::json::object();
    RunReal(s, &qs);
    const std::string tag = mpc_type + (ideal ? "_ideal_valves" : "");
    RecordProperty(tag + "_rmse_m", std::to_string(mpc.rmse_m));
    RecordProperty(tag + "_quasi_static_rmse_m", std::to_string(qs.rmse_m));
    EXPECT_LE(mpc.rmse_m, 0.5 * qs.rmse_m)
        << "mpc " << mpc.rmse_m << " m, quasi-static " << qs.rmse_m << " m";
    // The baseline pinned: the claim divides by it, so a baseline that got worse would make the
    // claim easier. One lap of the closed-loop quasi-static law measured 2.69 mm (ideal valves)
    // and 4.59 mm (the arm file's valves); 10 % leaves room for floating-point differences between
    // machines and is far below the factor 2 the claim is about.
    const double qs_expected = ideal ? 2.69e-3 : 4.59e-3;
    EXPECT_NEAR(qs.rmse_m, qs_expected, 0.1 * qs_expected);
    EXPECT_EQ(mpc.limit_violations, 0);
    EXPECT_EQ(qs.limit_violations, 0);
  }
}

// Paper: "corners (abrupt reference variations) are never missed due to the future knowledge".
// Measured as corner_overshoot_m (metrics.h): the tip never passes a corner of the unreachable
// square (0.24 m at z = −0.24 m) along the incoming edge direction by more than 5 mm.
TEST(PaperClaims, SquareCornersTurnedWithoutOvershoot) {
  for (const bool ideal : {true, false}) {
    const std::string mpc_type = ideal ? "robust_mpc" : "pressure_mpc";
    SCOPED_TRACE(mpc_type);
    Scenario s = PaperScenario("square", mpc_type, ideal);
    s.reference.period_s = 12;  // 3 s per edge keeps the test short
    s.duration_s = 13;
    RunMetrics m;
    RunReal(s, &m);
    RecordProperty(mpc_type + "_corner_overshoot_m", std::to_string(m.corner_overshoot_m));
    EXPECT_TRUE(std::isfinite(m.corner_overshoot_m));
    EXPECT_LE(m.corner_overshoot_m, 0.005);
    EXPECT_EQ(m.limit_violations, 0);
  }
}

}  // namespace
}  // namespace softmpc
