// The figure sim_to_real's claims (reports/sim_to_real.h, reports/paper.h), computed on runs built
// to pass and to fail them against a real run whose numbers are known by construction: a lab log
// whose tip is its reference shifted by 50 mm, so its RMS is 50 mm exactly.
#include "reports/sim_to_real.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "reports/paper.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// A lab MPC_logger file of 10 s at 20 Hz: a circle reference, the tip 50 mm off it along x.
std::string WriteLabLog(const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path file = dir / "MPC_logger_test.csv";
  std::ofstream f(file);
  f.precision(17);
  f << "timestamp, x, y, z, x_ref, y_ref, z_ref, err, q_0, q_1, q_2, q_3, p_0, p_1, p_2, p_3, p_4, "
       "p_5\n";
  for (int k = 0; k <= 200; ++k) {
    const double t = 0.05 * k, xr = 0.1 * std::cos(t), yr = 0.1 * std::sin(t);
    f << t << ", " << xr + 0.05 << ", " << yr << ", -0.25, " << xr << ", " << yr
      << ", -0.25, 0.05, 0, 0, 0, 0, 100, 0, 50, 100, 0, 50\n";
  }
  return file.string();
}

// A replay run of `scenario` on `plant`: its tip `offset` m off the reference along x.
RunRecord Replay(const std::string& log, const std::string& plant, int seed, double offset) {
  RunRecord r;
  r.scenario.name = "replay_test";
  r.scenario.plant.name = plant;
  r.scenario.controller.name = "lab_mpc";
  r.scenario.seed = seed;
  r.scenario.initial_log = log;
  r.scenario.metrics_skip_s = 1.0;
  r.id = "replay_test__lab_mpc__" + plant + "__s" + std::to_string(seed);
  double ss = 0;
  int n = 0;
  for (int k = 0; k <= 100; ++k) {
    LogRow row;
    row.time_s = 0.1 * k;
    row.ref = Eigen::Vector3d(0.1 * std::cos(row.time_s), 0.1 * std::sin(row.time_s), -0.25);
    row.tip = row.ref + Eigen::Vector3d(offset, 0, 0);
    row.p_cmd = Eigen::VectorXd::Zero(6);
    r.log.rows.push_back(row);
    if (row.time_s >= 1.0) {
      ss += offset * offset;
      ++n;
    }
  }
  r.log.num_chambers = 6;
  r.metrics.rmse_m = std::sqrt(ss / n);
  return r;
}

const ClaimCheck& Claim(const std::vector<ClaimCheck>& claims, const std::string& plant,
                        const std::string& text) {
  for (const auto& c : claims)
    if (c.plant == plant && c.claim.find(text) != std::string::npos) return c;
  throw std::runtime_error("no claim '" + text + "' on " + plant);
}

TEST(SimToReal, TheRealRunsRmsIsItsTipsDistanceFromItsReference) {
  const std::string log = WriteLabLog(fs::temp_directory_path() / "softmpc_sim_to_real_test");
  const RealRun real = LoadRealRun(log, 1.0);
  EXPECT_NEAR(real.rmse_m, 0.05, 1e-12);
  EXPECT_EQ(real.time_s.size(), 201u);
  EXPECT_DOUBLE_EQ(real.p_cmd_pa(3, 0), 100 * 100.0);  // mbar to Pa
  EXPECT_DOUBLE_EQ(real.p_cmd_pa(3, 5), 50 * 100.0);
}

TEST(SimToReal, ClaimsPassOnAFaithfulTwinAndFailOnOneBuiltToFail) {
  const std::string log = WriteLabLog(fs::temp_directory_path() / "softmpc_sim_to_real_test");
  std::vector<RunRecord> runs;
  // The twin: 45, 50, 55 mm over seeds (median 50, the real run inside the spread always).
  for (int s = 1; s <= 3; ++s) runs.push_back(Replay(log, "twin", s, 0.040 + 0.005 * s));
  // A control as close as the twin: it must fail its "fails the claim" check.
  runs.push_back(Replay(log, "identified_arm", 1, 0.052));
  // A control far off (20 mm): the ±30 % claim does fail on it, as it must.
  runs.push_back(Replay(log, "nominal_arm", 1, 0.020));
  const std::vector<ClaimCheck> c = CheckClaims("sim_to_real", runs);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_TRUE(Claim(c, "twin", "median RMS").pass);
  EXPECT_NEAR(Claim(c, "twin", "median RMS").value, 0.0, 1e-9);
  EXPECT_TRUE(Claim(c, "twin", "inside").pass);
  EXPECT_NEAR(Claim(c, "twin", "inside").value, 1.0, 1e-12);
  EXPECT_FALSE(Claim(c, "identified_arm", "median RMS").pass);  // 52 mm is within 30 %
  EXPECT_TRUE(Claim(c, "nominal_arm", "median RMS").pass);      // 20 mm is not
  EXPECT_THAT(FormatClaims(c), HasSubstr("**FAIL** sim_to_real on identified_arm"));

  // A twin 64 % too far (80, 82, 84 mm), its seeds all above the real run: both claims fail.
  std::vector<RunRecord> far;
  for (int s = 1; s <= 3; ++s) far.push_back(Replay(log, "twin", s, 0.078 + 0.002 * s));
  const std::vector<ClaimCheck> f = CheckClaims("sim_to_real", far);
  EXPECT_FALSE(Claim(f, "twin", "median RMS").pass);
  EXPECT_NEAR(Claim(f, "twin", "median RMS").value, 0.64, 1e-9);
  EXPECT_FALSE(Claim(f, "twin", "inside").pass);
  EXPECT_NEAR(Claim(f, "twin", "inside").value, 0.0, 1e-12);
  // And the figure's numbers name the log and both runs.
  const std::string md = FigureNumbers("sim_to_real", runs);
  EXPECT_THAT(md,
              HasSubstr("MPC_logger_test.csv | twin | 50.0 | 50.0 [45.0, 55.0] | 1.00 | 100 %"));
}

}  // namespace
}  // namespace softmpc
