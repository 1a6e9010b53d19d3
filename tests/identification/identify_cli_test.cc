// `softmpc excite` and `softmpc identify` end to end: exit codes, report contents, and that the
// written YAML is a valid arm for every other command.
#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <regex>
#include <sstream>
#include <string>
#include <vector>
#include <sys/wait.h>
#include <yaml-cpp/yaml.h>

#include "identification/log.h"
#include "model/arm_model.h"
#include "model/koopman_model.h"
#include "model/residual_model.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;
using ::testing::Not;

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

// The training and held-out samples per chamber, as `identify --holdout last-step` prints them.
struct PrintedSplit {
  int train_begin = -1, train_end = -1, held_begin = -1, held_end = -1;
};
std::vector<PrintedSplit> ParseSplit(const std::string& out) {
  std::vector<PrintedSplit> split(6);
  const std::regex line(R"(chamber (\d) \S+: 2 command steps; fit on samples \[(\d+), (\d+)\) t [0-9.]+-[0-9.]+ s; held out samples \[(\d+), (\d+)\))");
  for (auto it = std::sregex_iterator(out.begin(), out.end(), line); it != std::sregex_iterator();
       ++it) {
    const int c = std::stoi((*it)[1]);
    split.at(c) = {std::stoi((*it)[2]), std::stoi((*it)[3]), std::stoi((*it)[4]),
                   std::stoi((*it)[5])};
  }
  return split;
}

// "held-out (last step ...) pressure prediction RMSE (N samples): nominal X Pa, identified Y Pa"
std::array<double, 3> HeldOutRmse(const std::string& out) {
  std::smatch m;
  const std::regex r(R"(held-out \(last step of each chamber, not fitted\) pressure prediction RMSE \((\d+) samples\): nominal ([0-9.]+) Pa, identified ([0-9.]+) Pa)");
  if (!std::regex_search(out, m, r)) return {-1, -1, -1};
  return {std::stod(m[1]), std::stod(m[2]), std::stod(m[3])};
}

TEST(IdentifyCliTest, PressureFitRefusesToValidateOnItsTrainingLog) {
  const fs::path out = Temp("never_valves.yaml");
  fs::remove(out);
  CliRun r = Softmpc("identify --arm " + kArm + " --log " + kData +
                     "valve_step_log.csv --fit pressure --out " + out.string() + " --validate " +
                     kData + "valve_step_log.csv");
  EXPECT_EQ(r.code, 2) << r.out;  // a usage error: the command line is refused, nothing runs
  EXPECT_THAT(r.out, HasSubstr("softmpc: error: identify: --validate"));
  EXPECT_THAT(r.out, HasSubstr("is also a --log: validation on the training data is not held out"));
  EXPECT_FALSE(fs::exists(out));
}

// --holdout last-step on the shipped valve log: each chamber is fitted on its rise and validated
// on its fall, and the report says which samples are which. The written valves are the rise fit
// (chamber 1's τ = 0.0215 s is far from the 0.048 s all samples give: it saw no fall), pinned
// to 0.5 ms (the fit is deterministic on the file; the band absorbs solver tolerance and is
// below every chamber's standard error, 0.4-5.9 ms). The held-out numbers are those of
// PressureFitTest.RiseFitPredictsTheHeldOutFallsWorseThanTheArmFile…, to the printed 0.1 Pa.
TEST(IdentifyCliTest, PressureFitHoldsOutEachChambersLastStepAndSaysWhichSamples) {
  const fs::path out = Temp("valves.yaml");
  fs::remove(out);
  CliRun r = Softmpc("identify --arm " + kArm + " --log " + kData +
                     "valve_step_log.csv --fit pressure --holdout last-step --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("tau_s (std)"));
  EXPECT_THAT(r.out, HasSubstr("dead_time_s (std)"));
  const std::vector<PrintedSplit> split = ParseSplit(r.out);
  for (int c = 0; c < 6; ++c) {
    EXPECT_EQ(split[c].train_begin, 0) << c;
    EXPECT_GT(split[c].train_end, 0) << c;
    EXPECT_EQ(split[c].held_begin, split[c].train_end) << c;  // disjoint, nothing lost
    EXPECT_EQ(split[c].held_end, 6719) << c;
  }
  const std::array<double, 3> held = HeldOutRmse(r.out);
  EXPECT_EQ(held[0], 6 * 6719 - (split[0].train_end + split[1].train_end + split[2].train_end +
                                 split[3].train_end + split[4].train_end + split[5].train_end));
  EXPECT_NEAR(held[1], 387.8, 0.051);
  EXPECT_NEAR(held[2], 609.9, 0.051);
  const ArmParams p = LoadArmParams(out);
  ASSERT_EQ(p.valves.size(), 6u);
  const double tau[6] = {0.0458, 0.0215, 0.0502, 0.0369, 0.0413, 0.0523};
  const double dead[6] = {0.0257, 0.0292, 0.0253, 0.0469, 0.0288, 0.0367};
  for (int c = 0; c < 6; ++c) {
    EXPECT_NEAR(p.valves[c].tau_s, tau[c], 5e-4) << c;
    EXPECT_NEAR(p.valves[c].dead_time_s, dead[c], 5e-4) << c;
  }
  // The written arm is valid input to other commands.
  CliRun m = Softmpc("model --arm " + out.string() + " --q 0,0,0,0");
  EXPECT_EQ(m.code, 0) << m.out;
}

// End to end, the held-out samples never reach the fit: a copy of the log with every held-out
// measurement disturbed (±50 mbar) writes byte-identical valves while its held-out error moves;
// the same disturbance on the training samples changes the valves. Fails if the two sets share a
// sample.
TEST(IdentifyCliTest, PressureFitHeldOutSamplesDoNotReachTheWrittenValves) {
  const std::string src = kData + "valve_step_log.csv";
  const fs::path clean_out = Temp("holdout_clean.yaml");
  CliRun clean = Softmpc("identify --arm " + kArm + " --log " + src +
                         " --fit pressure --holdout last-step --out " + clean_out.string());
  ASSERT_EQ(clean.code, 0) << clean.out;
  const std::vector<PrintedSplit> split = ParseSplit(clean.out);
  std::vector<std::string> lines;
  {
    std::ifstream in(src);
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  ASSERT_EQ(lines.size(), 6720u);  // header + 6719 samples, none skipped
  auto write_disturbed = [&](const fs::path& file, bool held_out) {
    std::ofstream o(file);
    o << lines[0] << "\n";
    for (size_t i = 1; i < lines.size(); ++i) {
      const int k = static_cast<int>(i) - 1;
      std::vector<std::string> f;
      std::stringstream ss(lines[i]);
      for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
      for (int c = 0; c < 6; ++c) {
        const bool in_held = k >= split[c].held_begin && k < split[c].held_end;
        if (in_held == held_out)
          f[7 + c] = std::to_string(std::stod(f[7 + c]) + 50.0 * std::sin(0.37 * k));
      }
      for (size_t j = 0; j < f.size(); ++j) o << (j ? ", " : "") << f[j];
      o << "\n";
    }
  };
  const fs::path held_log = Temp("holdout_disturbed_held.csv"),
                 train_log = Temp("holdout_disturbed_train.csv");
  write_disturbed(held_log, true);
  write_disturbed(train_log, false);
  const fs::path held_out = Temp("holdout_held.yaml"), train_out = Temp("holdout_train.yaml");
  CliRun h = Softmpc("identify --arm " + kArm + " --log " + held_log.string() +
                     " --fit pressure --holdout last-step --out " + held_out.string());
  ASSERT_EQ(h.code, 0) << h.out;
  CliRun t = Softmpc("identify --arm " + kArm + " --log " + train_log.string() +
                     " --fit pressure --holdout last-step --out " + train_out.string());
  ASSERT_EQ(t.code, 0) << t.out;
  auto slurp = [](const fs::path& f) {
    std::ifstream in(f);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  EXPECT_EQ(slurp(held_out), slurp(clean_out));
  EXPECT_NE(slurp(train_out), slurp(clean_out));
  EXPECT_GT(HeldOutRmse(h.out)[2], HeldOutRmse(clean.out)[2] + 1000);
}

TEST(IdentifyCliTest, ExciteThenIdentifyDynamicsRecoversMismatchAndBeatsNominal) {
  const fs::path plant = Temp("plant.yaml");
  std::ofstream(plant) << "mismatch: {stiffness_scale: 0.8, damping_scale: 1.25, actuation_scale: 1.2}\n"
                          "sensor: {rotation_noise_rad: 0.001, pressure_noise_pa: 200.0, seed: 3}\n";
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
  const std::string sensor = "{rotation_noise_rad: 0.001, pressure_noise_pa: 200.0, seed: 3}";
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
    // An earlier run's output (maybe by an older softmpc, whose outputs --force does not
    // recognise: no .softmpc-output record) is the test's own to remove.
    fs::remove_all(out);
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

// Issue 31 item 8: the logs' rows are counted before anything is read, against config/limits.yaml
// (here a copy in the working directory with max_log_rows 1000); beyond it identify is refused
// with the estimate and --allow-large, and writes nothing. With --allow-large it runs and says
// the estimate first.
TEST(IdentifyCliTest, ALogBeyondTheWorkLimitsIsRefusedBeforeAnyWork) {
  const fs::path dir = Temp("limits");
  fs::remove_all(dir);
  fs::create_directories(dir / "config");
  std::ofstream(dir / "config" / "limits.yaml")
      << "max_log_rows: 1000\nlog_row_cost_s: {default: 0.01}\n";
  const fs::path out = dir / "valves.yaml";
  const std::string cmd = "cd " + dir.string() + " && " + SOFTMPC_EXE + " identify --arm " + kArm +
                          " --log " + kData + "valve_step_log.csv --fit pressure --out " +
                          out.string();
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string text;
  std::array<char, 4096> buf;
  for (size_t n; (n = fread(buf.data(), 1, buf.size(), p)) > 0;) text.append(buf.data(), n);
  EXPECT_NE(pclose(p), 0) << text;
  EXPECT_THAT(text, HasSubstr("identify: the 6719 rows"));
  EXPECT_THAT(text, HasSubstr("valve_step_log.csv exceed the work limits (config/limits.yaml): "
                              "6719 rows > max_log_rows 1000"));
  EXPECT_THAT(text, HasSubstr("estimate: about 67 s of compute"));
  EXPECT_THAT(text, HasSubstr("Pass --allow-large to run it anyway"));
  EXPECT_THAT(text, Not(HasSubstr("pressure dynamics")));  // no fit
  EXPECT_FALSE(fs::exists(out));
  // --allow-large: the estimate first, then the fit.
  p = popen((cmd + " --allow-large 2>&1").c_str(), "r");
  ASSERT_NE(p, nullptr);
  text.clear();
  for (size_t n; (n = fread(buf.data(), 1, buf.size(), p)) > 0;) text.append(buf.data(), n);
  EXPECT_EQ(pclose(p), 0) << text;
  EXPECT_THAT(text, HasSubstr("softmpc identify: 6719 rows (67 s of log) in 1 file(s): about 67 s "
                              "of compute"));
  EXPECT_THAT(text, HasSubstr("beyond the work limits: 6719 rows > max_log_rows 1000"));
  EXPECT_TRUE(fs::exists(out));
}

// Item 8: a long read or fit says where it is on stderr (--progress 0: every stage and
// iteration; the default is a line every 10 s, --quiet none).
TEST(IdentifyCliTest, ProgressLinesSayWhereALongFitIs) {
  const fs::path out = Temp("progress.yaml");
  CliRun r = Softmpc("identify --fit pressure --log " + kData + "valve_step_log.csv --out " +
                     out.string() + " --progress 0");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("softmpc identify: chamber 0 of 6: 6719 samples (elapsed 0:"));
  EXPECT_THAT(r.out, HasSubstr("softmpc identify: chamber 5 of 6"));
  // The arm fit says each stage as it starts and every 20th iteration of each solve
  // ("identify: <stage>", main's lines), in the order they run.
  const std::string dynamics = "identify --fit dynamics --log " + kData +
                               "MPC_logger_4.csv --out " + out.string() + " --max-iterations 20";
  r = Softmpc(dynamics + " --progress 0");
  EXPECT_EQ(r.code, 0) << r.out;
  std::size_t at = 0;
  for (const std::string line :
       {"identify: smoothing and linearising " + kData + "MPC_logger_4.csv (386 samples)\n",
        std::string("identify: equation-error fit\n"),
        std::string("identify: equation error: iteration 20 of at most 20, cost "),
        std::string("identify: output error, linearisation 1 of 2 (61 windows)\n"),
        std::string("identify: output error (linearisation 0): iteration 20 of at most 20, "),
        std::string("identify: re-linearising about the fit\n"),
        std::string("identify: output error, linearisation 2 of 2 (61 windows)\n"),
        std::string("identify: output error (linearisation 1): iteration 20 of at most 20, "),
        std::string("identify: uncertainty (covariance of the last stage)\n")}) {
    const std::size_t found = r.out.find(line, at);
    EXPECT_NE(found, std::string::npos) << "missing, or out of order: " << line << "\n" << r.out;
    if (found != std::string::npos) at = found + line.size();
  }
  r = Softmpc("identify --fit pressure --log " + kData + "valve_step_log.csv --out " +
              out.string() + " --progress 0 --quiet");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, Not(HasSubstr("softmpc identify:")));
  r = Softmpc(dynamics + " --progress 0 --quiet");  // the fit's stages are progress too
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, Not(HasSubstr("identify: ")));
  EXPECT_THAT(r.out, HasSubstr("wrote " + out.string()));
}

// Item 10: Ceres logs through glog ("WARNING: Logging before InitGoogleLogging()", "W... 
// trust_region_minimizer.cc:770] Step failed to evaluate"); none of it reaches the user, and
// the report gives each solve in softmpc's words.
TEST(IdentifyCliTest, CeresAndGlogLinesNeverReachTheUser) {
  const fs::path out = Temp("quiet.yaml");
  const CliRun r = Softmpc("identify --fit dynamics --log " + kData + "MPC_logger_4.csv --out " +
                           out.string() + " --max-iterations 20");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, Not(HasSubstr("InitGoogleLogging")));
  EXPECT_THAT(r.out, Not(HasSubstr("trust_region_minimizer")));
  EXPECT_THAT(r.out, Not(HasSubstr("Ceres Solver Report")));
  EXPECT_THAT(r.out, Not(::testing::ContainsRegex("\\.cc:[0-9]+\\]")));
  EXPECT_THAT(r.out, ::testing::ContainsRegex("equation error: (converged|stopped at the "
                                              "iteration limit) after [0-9]+ iterations"));
  EXPECT_THAT(r.out, HasSubstr("output error (linearisation 0): stopped at the iteration limit "
                               "after 20 iterations (cost"));
}

// Item 10: timestamps two rows apart by 1e-10 s in a 20 Hz log reached Ceres and SuiteSparse
// ("SuiteSparseQR returned R = nullptr", a Ceres report); now the log is refused before any fit,
// naming its file and line.
TEST(IdentifyCliTest, DegenerateTimestampsAreRefusedNamingFileAndLine) {
  const fs::path f = Temp("degenerate.csv");
  {
    std::ifstream in(kData + "MPC_logger_4.csv");
    std::ofstream o(f);
    std::string line;
    std::getline(in, line);
    o << line << "\n";
    for (int i = 0; std::getline(in, line); ++i) {
      const size_t comma = line.find(',');
      const double t = i % 2 == 0 ? 0.05 * i : 0.05 * (i - 1) + 1e-10;
      o << fmt::format("{:.12f}", t) << line.substr(comma) << "\n";
    }
  }
  const fs::path out = Temp("never_degenerate.yaml");
  fs::remove(out);
  const CliRun r = Softmpc("identify --fit dynamics --log " + f.string() + " --out " + out.string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr(f.string() + ":3: column 1: (timestamp) 1e-10 s is 1e-10 s "
                               "after the previous sample (line 2)"));
  EXPECT_THAT(r.out, Not(HasSubstr("SuiteSparse")));
  EXPECT_THAT(r.out, Not(HasSubstr("CHOLMOD")));
  EXPECT_THAT(r.out, Not(HasSubstr("Ceres")));
  EXPECT_FALSE(fs::exists(out));
}

// Item 10: what the fit's libraries say in their own names (ArmFitOptions' max_gap_s,
// EstimateQNoise) reaches the user as the flag and the file.
TEST(IdentifyCliTest, MessagesNameTheFlagAndTheFileNotTheLibrary) {
  const fs::path out = Temp("never_flags.yaml");
  fs::remove(out);
  CliRun r = Softmpc("identify --fit dynamics --log " + kData + "MPC_logger_4.csv --out " +
                     out.string() + " --max-gap 1e-9");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("every stretch between sample gaps longer than --max-gap 1e-09 s"));
  EXPECT_THAT(r.out, HasSubstr("MPC_logger_4.csv"));
  EXPECT_THAT(r.out, Not(HasSubstr("max_gap_s")));
  // A valve log (no q) given to the twin fit's --log.
  r = Softmpc("identify --fit twin --valve-log " + kData + "valve_step_log.csv --log " + kData +
              "valve_step_log.csv --out " + out.string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("identify: --log " + kData + "valve_step_log.csv: no q columns"));
  EXPECT_THAT(r.out, Not(HasSubstr("EstimateQNoise")));
  EXPECT_FALSE(fs::exists(out));
}

// Item 10: an --out that cannot be written (a name too long, a directory of /proc) is refused
// before the fit, with the reason; it was found only after the fit, as "could not write".
TEST(IdentifyCliTest, AnOutputThatCannotBeWrittenIsRefusedBeforeTheFit) {
  for (const std::string out : {Temp(std::string(300, 'a') + ".yaml").string(),
                                 std::string("/proc/1/softmpc_never.yaml")}) {
    SCOPED_TRACE(out);
    const CliRun r = Softmpc("identify --fit pressure --log " + kData +
                             "valve_step_log.csv --out " + out);
    // A refused command line (main's exit status 2: nothing run), said as softmpc's error.
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_THAT(r.out, HasSubstr("softmpc: error: identify: --out " + out +
                                 ": cannot write there: "));
    EXPECT_THAT(r.out, Not(HasSubstr("pressure dynamics")));  // no fit
  }
}

// Item 10: excite said its library's fields ("fade_s must be >= 0 and 2 fade_s < duration_s",
// "sample_time_s must be in (0, duration_s)"); it names its flags.
TEST(IdentifyCliTest, ExciteNamesItsFlagsNotTheLibrarysFields) {
  const fs::path out = Temp("never_excite.csv");
  CliRun r = Softmpc("excite --duration 0.5 --out " + out.string());
  EXPECT_EQ(r.code, 2) << r.out;  // a usage error: the command line is refused, nothing runs
  EXPECT_THAT(r.out, HasSubstr("softmpc: error: excite: --duration 0.5 s is too short for the "
                               "0.5 s fade in"));
  r = Softmpc("excite --duration 4 --dt 5 --out " + out.string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("softmpc: error: excite: --dt must be in (0, --duration)"));
  EXPECT_THAT(r.out, Not(HasSubstr("_s ")));
  EXPECT_FALSE(fs::exists(out));
}

TEST(IdentifyCliTest, UnknownFitIsRejected) {
  CliRun r = Softmpc("identify --log x.csv --fit stiffness --out y.yaml");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("--fit"));
}

}  // namespace
}  // namespace softmpc

namespace softmpc {
namespace {

// `identify --fit residual` end to end: on excitation runs of a plant stiffer-softer than the
// --arm (stiffness × 0.8), the residual written is a residual file of the arm's size that
// records its files and lowers the held-out prediction error; bad options are refused naming
// the file and the key (exit 2).
TEST(IdentifyCliTest, ResidualFitOnAMismatchedPlantWritesAResidualThatPredictsBetter) {
  const fs::path plant = Temp("residual_plant.yaml");
  std::ofstream(plant) << "mismatch: {stiffness_scale: 0.8}\n";
  const fs::path train = Temp("residual_train.csv"), held = Temp("residual_held.csv"),
                 out = Temp("residual.yaml");
  fs::remove(out);
  ASSERT_EQ(Softmpc("excite --arm " + kArm + " --plant cvode --plant-config " + plant.string() +
                    " --duration 10 --seed 3 --out " + train.string()).code, 0);
  ASSERT_EQ(Softmpc("excite --arm " + kArm + " --plant cvode --plant-config " + plant.string() +
                    " --duration 6 --seed 4 --out " + held.string()).code, 0);
  // 10 s give 100 windows: 40 features (160 weights) instead of the default 200.
  const fs::path options = Temp("residual_options.yaml");
  std::ofstream(options) << "residual_fit: {fourier_features: 40}\n";
  const CliRun r = Softmpc("identify --fit residual --arm " + kArm + " --log " + train.string() +
                           " --validate " + held.string() + " --residual-options " +
                           options.string() + " --horizons 0.5 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const ResidualModel m = LoadResidualModel(out);
  EXPECT_EQ(m.nq(), 4);
  EXPECT_EQ(m.nu(), 4);
  EXPECT_THAT(m.provenance_yaml, HasSubstr(train.string()));
  EXPECT_THAT(m.provenance_yaml, HasSubstr(held.string()));
  EXPECT_THAT(m.provenance_yaml, HasSubstr("seeds: [1]"));
  std::smatch match;
  const std::regex line(R"(held-out 0.50 s prediction RMSE: physics ([0-9.]+) rad \(diverged 0\), physics \+ residual ([0-9.]+) rad \(diverged 0\))");
  ASSERT_TRUE(std::regex_search(r.out, match, line)) << r.out;
  EXPECT_LT(std::stod(match[2]), 0.7 * std::stod(match[1])) << r.out;

  const fs::path bad = Temp("residual_bad_options.yaml");
  std::ofstream(bad) << "residual_fit:\n  ridge: -1\n";
  const CliRun b = Softmpc("identify --fit residual --arm " + kArm + " --log " + train.string() +
                           " --residual-options " + bad.string() + " --out " + Temp("never.yaml").string());
  EXPECT_EQ(b.code, 2) << b.out;
  EXPECT_THAT(b.out, HasSubstr(bad.string()));
  EXPECT_THAT(b.out, HasSubstr("residual_fit.ridge"));
}

// `identify --fit koopman` end to end: on an excitation run of the simulated arm, the file
// written is a Koopman model of the arm's size at the options' period that records its files and
// seeds, and it predicts the held-out run's q to within its motion at 0.5 s.
TEST(IdentifyCliTest, KoopmanFitWritesALiftedModelThatPredictsAHeldOutRun) {
  const fs::path train = Temp("koopman_train.csv"), held = Temp("koopman_held.csv"),
                 out = Temp("koopman.yaml");
  fs::remove(out);
  ASSERT_EQ(Softmpc("excite --arm " + kArm + " --plant cvode --duration 20 --seed 3 --out " +
                    train.string()).code, 0);
  ASSERT_EQ(Softmpc("excite --arm " + kArm + " --plant cvode --duration 8 --seed 4 --out " +
                    held.string()).code, 0);
  const CliRun r = Softmpc("identify --fit koopman --select none --arm " + kArm + " --log " +
                           train.string() + " --validate " + held.string() +
                           " --horizons 0.5 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const KoopmanModel m = LoadKoopmanModel(out.string());
  EXPECT_EQ(m.dictionary.nq, 4);
  EXPECT_EQ(m.dictionary.nu, 4);
  EXPECT_NEAR(m.dt_s, 1.0 / 15.0, 1e-12);
  EXPECT_THAT(m.provenance_yaml, HasSubstr(train.string()));
  EXPECT_THAT(m.provenance_yaml, HasSubstr(held.string()));
  EXPECT_THAT(m.provenance_yaml, HasSubstr("seeds: [1]"));
  EXPECT_THAT(m.provenance_yaml, HasSubstr("selection:\n  method: none"));
  std::smatch match;
  const std::regex line(R"(held-out 0.50 s prediction RMSE: koopman ([0-9.]+) rad \(([0-9]+) windows)");
  ASSERT_TRUE(std::regex_search(r.out, match, line)) << r.out;
  EXPECT_GT(std::stoi(match[2]), 10) << r.out;
  EXPECT_LT(std::stod(match[1]), 0.1) << r.out;
  // A --validate file that is also a --log is refused (exit 2).
  const CliRun b = Softmpc("identify --fit koopman --arm " + kArm + " --log " + train.string() +
                           " --validate " + train.string() + " --out " + Temp("never.yaml").string());
  EXPECT_EQ(b.code, 2) << b.out;
  // The options file's cv selection leaves one --log out: with one --log it is refused (exit 2);
  // with two, the file records the selection over those two only, never the --validate file.
  const CliRun one = Softmpc("identify --fit koopman --arm " + kArm + " --log " + train.string() +
                             " --out " + Temp("never.yaml").string());
  EXPECT_EQ(one.code, 2) << one.out;
  EXPECT_THAT(one.out, HasSubstr("at least 2 --log files"));
  const fs::path train2 = Temp("koopman_train2.csv"), cv = Temp("koopman_cv.yaml");
  ASSERT_EQ(Softmpc("excite --arm " + kArm + " --plant cvode --duration 12 --seed 5 --out " +
                    train2.string()).code, 0);
  const CliRun c = Softmpc("identify --fit koopman --arm " + kArm + " --log " + train.string() +
                           " " + train2.string() + " --validate " + held.string() +
                           " --horizons 0.5 --out " + cv.string());
  ASSERT_EQ(c.code, 0) << c.out;
  EXPECT_THAT(c.out, HasSubstr("selection: leave-one-log-out over the 2 --log files"));
  const YAML::Node prov = YAML::Load(LoadKoopmanModel(cv.string()).provenance_yaml);
  ASSERT_TRUE(prov["selection"]["logs"]) << c.out;
  EXPECT_EQ(prov["selection"]["method"].as<std::string>(), "cv");
  EXPECT_EQ(prov["selection"]["logs"].size(), 2u);
  for (const auto& l : prov["selection"]["logs"])
    EXPECT_NE(l.as<std::string>(), held.string());
  EXPECT_GE(prov["selection"]["chosen"].as<int>(), 0);
}

}  // namespace
}  // namespace softmpc
