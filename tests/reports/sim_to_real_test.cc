// The figure sim_to_real's claims (reports/sim_to_real.h, reports/paper.h), computed on runs built
// to pass and to fail them against a real run whose numbers are known by construction: a lab log
// whose tip is its reference shifted by 50 mm plus a 2 Hz swing of 4 mm along x, so its error's
// RMS is √(50² + 4²/2) mm and its fast part 4/√2 mm.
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

constexpr double kSwingHz = 2.0, kRealSwingM = 0.004;

// The x offset of a run's tip from its reference at time t: offset plus a 2 Hz swing.
double Offset(double t, double offset, double swing) {
  return offset + swing * std::sin(2 * M_PI * kSwingHz * t);
}

// A lab MPC_logger file of 10 s at 20 Hz: a circle reference, the tip 50 mm off it along x,
// swinging by 4 mm at 2 Hz.
std::string WriteLabLog(const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path file = dir / "MPC_logger_test.csv";
  std::ofstream f(file);
  f.precision(17);
  f << "timestamp, x, y, z, x_ref, y_ref, z_ref, err, q_0, q_1, q_2, q_3, p_0, p_1, p_2, p_3, p_4, "
       "p_5\n";
  for (int k = 0; k <= 200; ++k) {
    const double t = 0.05 * k, xr = 0.1 * std::cos(t), yr = 0.1 * std::sin(t);
    f << t << ", " << xr + Offset(t, 0.05, kRealSwingM) << ", " << yr << ", -0.25, " << xr << ", " << yr
      << ", -0.25, 0.05, 0, 0, 0, 0, 100, 0, 50, 100, 0, 50\n";
  }
  return file.string();
}

// A replay run of `scenario` on `plant` at 20 Hz: its tip `offset` m off the reference along x,
// swinging by `swing` m at 2 Hz.
RunRecord Replay(const std::string& log, const std::string& plant, int seed, double offset,
                 double swing) {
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
  for (int k = 0; k <= 200; ++k) {
    LogRow row;
    row.time_s = 0.05 * k;
    row.ref = Eigen::Vector3d(0.1 * std::cos(row.time_s), 0.1 * std::sin(row.time_s), -0.25);
    const double e = Offset(row.time_s, offset, swing);
    row.tip = row.ref + Eigen::Vector3d(e, 0, 0);
    row.p_cmd = Eigen::VectorXd::Zero(6);
    r.log.rows.push_back(row);
    if (row.time_s >= 1.0) {
      ss += e * e;
      ++n;
    }
  }
  r.log.num_chambers = 6;
  r.metrics.rmse_m = std::sqrt(ss / n);
  return r;
}

// A directory of this test's own: ctest runs the tests of one binary in parallel, and a log
// one test is writing must not be the one another reads.
fs::path TestDirectory() {
  return fs::temp_directory_path() /
         ("softmpc_sim_to_real_test_" +
          std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
}

const ClaimCheck& Claim(const std::vector<ClaimCheck>& claims, const std::string& plant,
                        const std::string& text) {
  for (const auto& c : claims)
    if (c.plant == plant && c.claim.find(text) != std::string::npos) return c;
  throw std::runtime_error("no claim '" + text + "' on " + plant);
}

TEST(SimToReal, TheRealRunsRmsIsItsTipsDistanceFromItsReference) {
  const std::string log = WriteLabLog(TestDirectory());
  const RealRun real = LoadRealRun(log, 1.0);
  double ss = 0;  // the samples at or after 1 s, t = 0.05 k
  for (int k = 20; k <= 200; ++k) ss += std::pow(Offset(0.05 * k, 0.05, kRealSwingM), 2);
  EXPECT_NEAR(real.rmse_m, std::sqrt(ss / 181), 1e-12);
  EXPECT_EQ(real.time_s.size(), 201u);
  EXPECT_DOUBLE_EQ(real.p_cmd_pa(3, 0), 100 * 100.0);  // mbar to Pa
  EXPECT_DOUBLE_EQ(real.p_cmd_pa(3, 5), 50 * 100.0);
}

// The fast part is the RMS of the band's content: a/√2 for a sinusoid of amplitude a inside the
// band, whatever rides beside it outside the band (a constant, a slow swing, a fast one), and
// nothing of those alone.
TEST(SimToReal, TheFastPartIsTheRmsOfTheErrorsContentInTheBand) {
  auto trace = [](double a_in, double a_slow, double a_fast) {
    std::vector<std::pair<double, double>> t;
    for (int k = 0; k <= 2000; ++k) {  // 20 s at 100 Hz
      const double s = 0.01 * k;
      t.emplace_back(s, 0.08 + a_in * std::sin(2 * M_PI * 2.1 * s + 0.3) +
                            a_slow * std::sin(2 * M_PI * 0.2 * s) +
                            a_fast * std::sin(2 * M_PI * 5.5 * s));
    }
    return t;
  };
  EXPECT_NEAR(BandRms(trace(0.005, 0, 0), 1, 19, 1.2, 3), 0.005 / std::sqrt(2.0), 1e-4);
  EXPECT_NEAR(BandRms(trace(0.005, 0.02, 0.01), 1, 19, 1.2, 3), 0.005 / std::sqrt(2.0), 2e-4);
  EXPECT_LT(BandRms(trace(0, 0.02, 0.01), 1, 19, 1.2, 3), 1e-4);  // 0.5 % of the swings
  EXPECT_NEAR(BandRms(trace(0, 0, 0), 1, 19, 1.2, 3), 0, 1e-12);
  EXPECT_TRUE(std::isnan(BandRms(trace(0.005, 0, 0), 1, 1.2, 1.2, 3)));  // too few samples
}

TEST(SimToReal, ClaimsPassOnAFaithfulTwinAndFailOnOneBuiltToFail) {
  const std::string log = WriteLabLog(TestDirectory());
  std::vector<RunRecord> runs;
  // The twin: 45, 50, 55 mm over seeds with the real run's swing (median as the real run's, the
  // real run inside the spread always).
  for (int s = 1; s <= 3; ++s)
    runs.push_back(Replay(log, "twin", s, 0.040 + 0.005 * s, kRealSwingM));
  // A smooth control as close in RMS as the twin: it fails the fast part, as a twin without its
  // parts must.
  runs.push_back(Replay(log, "identified_arm", 1, 0.052, 0));
  // A control as close as the twin in both: its "must fail" check fails.
  runs.push_back(Replay(log, "close_arm", 1, 0.052, 0.0045));
  // A control far off (20 mm) with the real swing: the RMS fails, as it must.
  runs.push_back(Replay(log, "nominal_arm", 1, 0.020, kRealSwingM));
  const std::vector<ClaimCheck> c = CheckClaims("sim_to_real", runs);
  ASSERT_EQ(c.size(), 6u);
  EXPECT_TRUE(Claim(c, "twin", "median RMS").pass);
  EXPECT_NEAR(Claim(c, "twin", "median RMS").value, 0.0, 1e-9);
  EXPECT_TRUE(Claim(c, "twin", "fast part").pass);
  EXPECT_NEAR(Claim(c, "twin", "fast part").value, 0.0, 1e-9);
  EXPECT_TRUE(Claim(c, "twin", "inside").pass);
  EXPECT_NEAR(Claim(c, "twin", "inside").value, 1.0, 1e-12);
  EXPECT_TRUE(Claim(c, "identified_arm", "must fail").pass);  // no swing: fast part off by 100 %
  EXPECT_NEAR(Claim(c, "identified_arm", "must fail").value, 1.0, 1e-9);
  EXPECT_FALSE(Claim(c, "close_arm", "must fail").pass);      // within 30 % in both
  EXPECT_TRUE(Claim(c, "nominal_arm", "must fail").pass);     // 20 mm against 50
  EXPECT_THAT(FormatClaims(c), HasSubstr("**FAIL** sim_to_real on close_arm"));

  // A twin 64 % too far (80, 82, 84 mm) with twice the swing, its seeds all above the real run:
  // every claim fails.
  std::vector<RunRecord> far;
  for (int s = 1; s <= 3; ++s)
    far.push_back(Replay(log, "twin", s, 0.078 + 0.002 * s, 2 * kRealSwingM));
  const std::vector<ClaimCheck> f = CheckClaims("sim_to_real", far);
  EXPECT_FALSE(Claim(f, "twin", "median RMS").pass);
  EXPECT_NEAR(Claim(f, "twin", "median RMS").value, 0.64, 0.01);
  EXPECT_FALSE(Claim(f, "twin", "fast part").pass);
  EXPECT_NEAR(Claim(f, "twin", "fast part").value, 1.0, 1e-9);
  EXPECT_FALSE(Claim(f, "twin", "inside").pass);
  EXPECT_NEAR(Claim(f, "twin", "inside").value, 0.0, 1e-12);
  // And the figure's numbers name the log and both runs, with the fast parts (2.7 mm: 4/√2 less
  // what resampling the 20 Hz rows at 15 Hz loses).
  const std::string md = FigureNumbers("sim_to_real", runs);
  EXPECT_THAT(md, HasSubstr("MPC_logger_test.csv | twin | 50.1 | 50.1 [45.1, 55.1] | 1.00 | "
                            "100 % | 2.7 | 2.7 | 1.00 |"));
}

// twin_damping: the claim holds where the shipped twin's replays swing as the real run does and a
// grid neighbour swings more, and fails where a neighbour matches better; a plant that does not
// swing at all is as far as it gets (a ratio of rounding error).
TEST(SimToReal, TheDampingFitPicksThePlantWhoseSwingMatchesTheRealRuns) {
  const std::string log = WriteLabLog(TestDirectory());
  auto grid = [&](double twin_swing, double other_swing) {
    std::vector<RunRecord> runs;
    for (int s = 1; s <= 3; ++s) {
      runs.push_back(Replay(log, "twin", s, 0.05, twin_swing));
      runs.push_back(Replay(log, "damping_0.5", s, 0.05, other_swing));
      runs.push_back(Replay(log, "damping_off", s, 0.05, 0));
    }
    return runs;
  };
  const auto rows = SimToRealRows(grid(kRealSwingM, 1.5 * kRealSwingM), 1.2, 3);
  const auto means = FastRatioGeometricMeans(rows);
  ASSERT_EQ(means.size(), 3u);
  EXPECT_EQ(means[0].first, "twin");
  EXPECT_NEAR(means[0].second, 1.0, 1e-9);
  EXPECT_NEAR(means[1].second, 1.5, 1e-6);
  EXPECT_LT(means[2].second, 1e-6);  // no swing: the ratio is rounding
  const auto pass = CheckClaims("twin_damping", grid(kRealSwingM, 1.5 * kRealSwingM));
  ASSERT_EQ(pass.size(), 1u);
  EXPECT_TRUE(pass[0].pass);
  EXPECT_NEAR(pass[0].limit, std::log(1.5), 1e-6);
  const auto fail = CheckClaims("twin_damping", grid(2 * kRealSwingM, 1.1 * kRealSwingM));
  EXPECT_FALSE(fail[0].pass);
  EXPECT_THAT(fail[0].claim, HasSubstr("best other: damping_0.5"));
  EXPECT_THAT(FigureNumbers("twin_damping", grid(kRealSwingM, 1.5 * kRealSwingM)),
              HasSubstr("| damping_0.5 | 1.50 |"));
}

}  // namespace
}  // namespace softmpc
