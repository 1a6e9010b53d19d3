// `softmpc excite` and `softmpc identify` end to end: exit codes, report contents, and that the
// written YAML is a valid arm for every other command.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>
#include <sys/wait.h>

#include "identification/log.h"
#include "model/arm_model.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;

struct CliRun {
  int code = -1;
  std::string out;  // stdout and stderr
};

CliRun Softmpc(const std::string& args) {
  const std::string cmd = std::string(SOFTMPC_EXE) + " " + args + " 2>&1";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

const std::string kArm = SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml";
const std::string kData = SOFTMPC_SOURCE_DIR "/data/sopra/";

fs::path Temp(const std::string& name) {
  return fs::temp_directory_path() / ("softmpc_identify_cli_" + name);
}

TEST(IdentifyCliTest, PressureFitOnRealValveLogWritesValvesPerChamber) {
  const fs::path out = Temp("valves.yaml");
  fs::remove(out);
  CliRun r = Softmpc("identify --arm " + kArm + " --log " + kData + "valve_step_log.csv --fit pressure --out " +
                  out.string() + " --validate " + kData + "valve_step_log.csv");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("tau_s (std)"));
  EXPECT_THAT(r.out, HasSubstr("dead_time_s (std)"));
  EXPECT_THAT(r.out, HasSubstr("held-out pressure prediction RMSE"));
  const ArmParams p = LoadArmParams(out);
  ASSERT_EQ(p.valves.size(), 6u);
  for (const auto& v : p.valves) {
    EXPECT_GT(v.tau_s, 0.005);
    EXPECT_LT(v.tau_s, 0.5);
    EXPECT_GE(v.dead_time_s, 0.0);
    EXPECT_LT(v.dead_time_s, 0.2);
    EXPECT_NE(v.tau_s, 0.06);  // not the nominal value copied through
  }
  // The written arm is valid input to other commands.
  CliRun m = Softmpc("model --arm " + out.string() + " --q 0,0,0,0");
  EXPECT_EQ(m.code, 0) << m.out;
}

TEST(IdentifyCliTest, ExciteThenIdentifyDynamicsRecoversMismatchAndBeatsNominal) {
  const fs::path plant = Temp("plant.yaml");
  std::ofstream(plant) << "mismatch: {stiffness_scale: 0.8, damping_scale: 1.25, actuation_scale: 1.2}\n"
                          "sensor: {rotation_noise_rad: 0.001, pressure_noise_Pa: 200.0, seed: 3}\n";
  const fs::path train = Temp("train.csv"), held = Temp("held.csv"), out = Temp("arm.yaml");
  CliRun e1 = Softmpc("excite --arm " + kArm + " --plant cvode --plant-config " + plant.string() +
                   " --duration 10 --seed 3 --out " + train.string());
  ASSERT_EQ(e1.code, 0) << e1.out;
  CliRun e2 = Softmpc("excite --arm " + kArm + " --plant cvode --plant-config " + plant.string() +
                   " --kind chirp --duration 5 --out " + held.string());
  ASSERT_EQ(e2.code, 0) << e2.out;
  const TimeSeriesLog log = ReadLog(train);
  EXPECT_EQ(log.size(), 1001);
  EXPECT_TRUE(log.has_q() && log.has_p_cmd() && log.has_p_meas());
  EXPECT_LE(log.p_cmd.maxCoeff(), 50000.0);
  EXPECT_GE(log.p_cmd.minCoeff(), 0.0);

  CliRun r = Softmpc("identify --arm " + kArm + " --log " + train.string() +
                  " --fit dynamics --out " + out.string() + " --validate " + held.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("k_s N*m/rad (std)"));
  EXPECT_THAT(r.out, HasSubstr("output-error RMS"));
  EXPECT_THAT(r.out, HasSubstr("held-out 0.50 s prediction RMSE"));
  const ArmParams nominal = LoadArmParams(kArm);
  const ArmParams p = LoadArmParams(out);
  for (int s = 0; s < 2; ++s) {
    EXPECT_NEAR(p.segments[s].stiffness_nm_per_rad, 0.8 * nominal.segments[s].stiffness_nm_per_rad,
                0.05 * 0.8 * nominal.segments[s].stiffness_nm_per_rad);
    EXPECT_NEAR(p.segments[s].damping_nms_per_rad, 1.25 * nominal.segments[s].damping_nms_per_rad,
                0.05 * 1.25 * nominal.segments[s].damping_nms_per_rad);
    EXPECT_NEAR(p.segments[s].actuation_gain_nm_per_pa,
                1.2 * nominal.segments[s].actuation_gain_nm_per_pa,
                0.05 * 1.2 * nominal.segments[s].actuation_gain_nm_per_pa);
  }
  CliRun sim = Softmpc("simulate --arm " + out.string() + " --pressures 10000,0,0,0,0,0 --duration 0.2");
  EXPECT_EQ(sim.code, 0) << sim.out;
}

TEST(IdentifyCliTest, MalformedLogFailsNamingFileLineAndColumn) {
  const fs::path bad = Temp("bad.csv");
  std::ofstream(bad) << "time(sec), p_des[0], p_meas[0]\n0.01, 0, 0\n0.02, 3x0, 0\n";
  const fs::path out = Temp("never.yaml");
  fs::remove(out);
  CliRun r = Softmpc("identify --log " + bad.string() + " --fit pressure --out " + out.string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr(bad.string() + ":3: column 2: (p_des[0]) expected a number, found '3x0'"));
  EXPECT_FALSE(fs::exists(out));
}

TEST(IdentifyCliTest, NaNRowsAreWarnedAboutAndSkipped) {
  // A valve log with a NaN row in the middle of a step response.
  const fs::path f = Temp("nan_valves.csv");
  {
    std::ofstream o(f);
    o << "time(sec), p_des[0], p_des[1], p_des[2], p_des[3], p_des[4], p_des[5], "
         "p_meas[0], p_meas[1], p_meas[2], p_meas[3], p_meas[4], p_meas[5]\n";
    double y = 0;
    for (int k = 0; k < 400; ++k) {
      const double t = 0.01 * k, u = (k >= 50 && k < 250) ? 300 : 0;
      if (k == 120) {
        o << t << ", " << u << ", 0, 0, 0, 0, 0, nan, 0, 0, 0, 0, 0\n";
        continue;
      }
      o << t << ", " << u << ", 0, 0, 0, 0, 0, " << y << ", 0, 0, 0, 0, 0\n";
      if (k >= 4) y += (((k - 4) >= 50 && (k - 4) < 250 ? 300.0 : 0.0) - y) * (1 - std::exp(-0.01 / 0.05));
    }
  }
  CliRun r = Softmpc("identify --log " + f.string() + " --fit pressure --out " + Temp("nan.yaml").string());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("1 row(s) with NaN or missing values skipped"));
  EXPECT_THAT(r.out, HasSubstr(f.string() + ":122: row skipped: column 8 (p_meas[0]) is not finite"));
  EXPECT_THAT(r.out, HasSubstr("chamber 1: kept nominal"));  // chambers 1-5 not excited
  const ArmParams p = LoadArmParams(Temp("nan.yaml"));
  EXPECT_NEAR(p.valves[0].tau_s, 0.05, 0.005);
  EXPECT_NEAR(p.valves[0].dead_time_s, 0.04, 0.005);
  EXPECT_DOUBLE_EQ(p.valves[1].tau_s, 0.06);
}

double SummaryRmse(const fs::path& summary_csv) {
  std::ifstream in(summary_csv);
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  auto split = [](const std::string& line) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    return f;
  };
  const auto h = split(header), v = split(row);
  for (size_t i = 0; i < h.size() && i < v.size(); ++i)
    if (h[i] == "rmse_m") return std::stod(v[i]);
  return std::nan("");
}

// Closed-loop payoff: the robust MPC tracks the circle on the BulletPlant better with PCC
// parameters identified from an excitation run of that plant than with the nominal ones. The
// MPC runs without its disturbance estimate (the paper's formulation), which would otherwise
// absorb most of the parameter error itself and hide what the identification buys.
TEST(IdentifyCliTest, RobustMpcTracksBetterOnBulletPlantWithIdentifiedParameters) {
  const std::string mismatch =
      "{arm_file: " + kArm + ", stiffness_scale: 0.8, damping_scale: 1.4, actuation_scale: 1.15}";
  const std::string sensor = "{rotation_noise_rad: 0.001, pressure_noise_Pa: 200.0, seed: 3}";
  const fs::path plant = Temp("bullet_plant.yaml");
  std::ofstream(plant) << "mismatch: " << mismatch << "\nsensor: " << sensor << "\n";
  const fs::path log = Temp("bullet_excite.csv"), ident = Temp("bullet_arm.yaml");
  CliRun e = Softmpc("excite --arm " + kArm + " --plant bullet --plant-config " + plant.string() +
                     " --duration 12 --seed 3 --out " + log.string());
  ASSERT_EQ(e.code, 0) << e.out;
  CliRun id = Softmpc("identify --arm " + kArm + " --log " + log.string() +
                      " --fit dynamics --out " + ident.string());
  ASSERT_EQ(id.code, 0) << id.out;
  double rmse[2];
  const std::string arms[2] = {kArm, ident.string()};
  for (int i = 0; i < 2; ++i) {
    const fs::path scenario = Temp("payoff_" + std::to_string(i) + ".yaml");
    std::ofstream(scenario)
        << "name: payoff\narm: " << arms[i]
        << "\nplant:\n  type: bullet\n  step_s: 0.01\n  options:\n    mismatch: " << mismatch
        << "\n    sensor: " << sensor
        << "\ncontroller: {type: robust_mpc, rate_hz: 15, options: {horizon: 7, disturbance: "
           "{enabled: false}}}\n"
           "reference: {type: circle, centre_m: [0.0, 0.0, -0.26], radius_m: 0.10, period_s: "
           "10.0, turns: 1}\nsettle_s: 1.0\nseed: 1\ninitial: at_reference\n"
           "metrics: {skip_s: 1.0, max_lag_s: 2.0}\n";
    const fs::path out = Temp("payoff_run_" + std::to_string(i));
    CliRun r = Softmpc("run " + scenario.string() + " -o " + out.string() + " --force --quiet --no-plots");
    ASSERT_EQ(r.code, 0) << r.out;
    rmse[i] = SummaryRmse(out / "summary.csv");
    // The closed-loop run log is itself a valid identification input.
    for (const auto& entry : fs::directory_iterator(out / "runs")) {
      const TimeSeriesLog run = ReadLog(entry.path() / "log.csv");
      EXPECT_TRUE(run.has_q() && run.has_dq() && run.has_p_cmd() && run.has_p_meas());
      EXPECT_GT(run.size(), 100);
    }
  }
  std::cout << "robust MPC circle on the BulletPlant: tracking RMSE nominal " << rmse[0]
            << " m, identified " << rmse[1] << " m, ratio " << rmse[1] / rmse[0] << "\n";
  EXPECT_LT(rmse[1], 0.95 * rmse[0]);
}

TEST(IdentifyCliTest, UnknownFitIsRejected) {
  CliRun r = Softmpc("identify --log x.csv --fit stiffness --out y.yaml");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("--fit"));
}

}  // namespace
}  // namespace softmpc
