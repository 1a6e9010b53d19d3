// The free-run check (experiments/free_run.h): on the identified arm it reproduces the
// identification's 0.5 s prediction error on the same windows (two independent integrations:
// RK4 on interpolated valve pressures there, CVODE with the valves inside the plant here); a
// stochastic plant's spread is computed over its seeds; bad input is refused.
#include "experiments/free_run.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>

#include "identification/log.h"
#include "identification/simulation.h"
#include "plants/options.h"
#include "plants/plant_factory.h"
#include "tests/common/arm_fixtures.h"

namespace softmpc {
namespace {

using testing::ShippedArm;
using testing::ShippedArmFile;

const std::string kLog = SOFTMPC_SOURCE_DIR "/data/sopra/MPC_logger_6.csv";

// The cvode plant on `arm_file` (as the twin with every part off).
FreeRunPlant Cvode(const std::string& name, const ArmModel& controller,
                   const std::string& arm_file) {
  YAML::Node o;
  o["rtol"] = 1e-8;
  o["atol"] = 1e-10;
  o["mismatch"]["arm_file"] = arm_file;
  return {name,
          [&controller, o](std::uint64_t) {
            return MakePlant("twin", controller, o, {}, std::nullopt, "test", "test");
          },
          false};
}

TEST(FreeRun, ReproducesTheIdentificationsPredictionErrorOnTheSameWindows) {
  const TimeSeriesLog log = ReadLog(kLog);
  const ArmModel nominal = ShippedArm("sopra_mirrored.yaml");
  const ArmModel identified = ShippedArm("sopra_identified.yaml");
  FreeRunOptions o;
  o.horizons_s = {0.5};
  o.smoothing.half_window_s = 0.1;
  const FreeRunResult r =
      RunFreeRun({log},
                 {Cvode("identified", nominal, ShippedArmFile("sopra_identified.yaml")),
                  Cvode("nominal", nominal, ShippedArmFile("sopra_mirrored.yaml"))},
                 1, o);
  ASSERT_EQ(r.errors.size(), 2u);
  PredictionOptions p;
  p.horizon_s = 0.5;
  p.stride_s = 0.25;
  p.max_gap_s = o.max_gap_s;
  p.smoothing = o.smoothing;
  for (const FreeRunError& e : r.errors) {
    const ArmModel& arm = e.plant == "identified" ? identified : nominal;
    const PredictionError id = MultiStepPredictionError(arm, {log}, p);
    std::cout << "[ measured ] " << e.plant << ": free run " << e.rmse_rad << " rad, " << e.windows
              << " windows; identification " << id.rmse_rad << " rad, " << id.windows
              << " windows\n";
    EXPECT_EQ(e.windows, id.windows);
    EXPECT_EQ(e.samples, id.samples);
    EXPECT_EQ(e.diverged, 0);
    EXPECT_NEAR(e.rmse_rad, id.rmse_rad, 0.02 * id.rmse_rad) << e.plant;  // measured: 0.4 %, 0.05 %
  }
  // And the two arms differ by far more than that agreement.
  EXPECT_GT(r.errors[1].rmse_rad, 1.5 * r.errors[0].rmse_rad);
}

TEST(FreeRun, AStochasticPlantsSpreadIsOverItsSeeds) {
  TimeSeriesLog log = ReadLog(kLog);
  const ArmModel nominal = ShippedArm("sopra_mirrored.yaml");
  // A twin with a strong disturbance only, on the first 3 s of the log.
  YAML::Node o;
  o["rtol"] = 1e-6;
  o["atol"] = 1e-8;
  o["mismatch"]["arm_file"] = ShippedArmFile("sopra_identified.yaml");
  o["disturbance"]["enabled"] = true;
  o["disturbance"]["std_nm"] = std::vector<double>{0.01, 0.01, 0.002, 0.002};
  o["disturbance"]["correlation_time_s"] = std::vector<double>{0.3, 0.3, 0.3, 0.3};
  FreeRunPlant twin{"twin",
                    [&nominal, o](std::uint64_t seed) {
                      return MakePlant("twin", nominal, o, {}, seed, "test", "test");
                    },
                    true};
  int n = 0;
  while (n < log.size() && log.time[n] < 3.0) ++n;
  log.time.conservativeResize(n);
  log.q.conservativeResize(n, Eigen::NoChange);
  log.p_cmd.conservativeResize(n, Eigen::NoChange);
  log.piece_starts = {0};
  FreeRunOptions fo;
  fo.horizons_s = {1.0};
  const FreeRunResult r = RunFreeRun({log}, {twin}, 3, fo);
  ASSERT_EQ(r.errors.size(), 3u);
  EXPECT_NE(r.errors[0].rmse_rad, r.errors[1].rmse_rad);  // the seeds differ
  ASSERT_EQ(r.spreads.size(), 1u);
  EXPECT_EQ(r.spreads[0].seeds, 3);
  EXPECT_GT(r.spreads[0].scored, 0);
  EXPECT_GE(r.spreads[0].inside_fraction, 0.0);
  EXPECT_LE(r.spreads[0].inside_fraction, 1.0);
  const std::string table = FormatFreeRun(r);
  EXPECT_NE(table.find("inside"), std::string::npos) << table;
}

TEST(FreeRun, RefusesBadInput) {
  FreeRunOptions o;
  o.horizons_s = {};
  EXPECT_THROW(RunFreeRun({}, {}, 1, o), std::invalid_argument);
  TimeSeriesLog no_commands;
  no_commands.source = "empty.csv";
  EXPECT_THROW(RunFreeRun({no_commands}, {}, 1, {}), std::invalid_argument);
}

}  // namespace
}  // namespace softmpc
