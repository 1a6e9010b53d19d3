#include "identification/pressure_fit.h"
#include "model/arm_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <iterator>
#include <random>
#include <regex>

namespace softmpc {
namespace {

// A log of `nc` chambers stepped in turn (as the lab's valve log), through known valves, with
// jittered sampling and Gaussian sensor noise.
TimeSeriesLog SyntheticValveLog(const std::vector<double>& tau, const std::vector<double>& dead,
                                double noise_pa, unsigned seed) {
  const int nc = static_cast<int>(tau.size());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.002, 0.002);
  std::normal_distribution<double> noise(0.0, noise_pa);
  const double dt = 0.01, hold = 2.0;
  const int n = static_cast<int>(nc * 2 * hold / dt);
  TimeSeriesLog log;
  log.source = "synthetic";
  log.time.resize(n);
  for (int k = 0; k < n; ++k) log.time[k] = k * dt + jitter(rng);
  log.p_cmd = Eigen::MatrixXd::Zero(n, nc);
  log.p_meas.resize(n, nc);
  for (int c = 0; c < nc; ++c) {
    for (int k = 0; k < n; ++k) {
      double t = k * dt;
      double start = c * 2 * hold + 0.3;
      if (t >= start && t < start + hold) log.p_cmd(k, c) = 30000.0;
      if (t >= start + 0.5 * hold && t < start + 0.75 * hold) log.p_cmd(k, c) = 15000.0;
    }
    Eigen::VectorXd y = SimulateValve(log.time, log.p_cmd.col(c), 0.0, tau[c], dead[c]);
    for (int k = 0; k < n; ++k) log.p_meas(k, c) = y[k] + noise(rng);
  }
  log.piece_starts = {0};
  return log;
}

TEST(PressureFitTest, SimulateValveMatchesClosedFormStepResponse) {
  Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(101, 0.0, 1.0);
  Eigen::VectorXd u = Eigen::VectorXd::Constant(101, 1000.0);
  u[0] = 0;  // step at t = 0.01 (zero-order hold of u[0] over [0, 0.01))
  Eigen::VectorXd y = SimulateValve(t, u, 0.0, 0.1, 0.0437);
  for (int k = 0; k < 101; ++k) {
    double s = t[k] - 0.0437 - 0.01;
    double expect = s <= 0 ? 0.0 : 1000.0 * (1 - std::exp(-s / 0.1));
    EXPECT_NEAR(y[k], expect, 1e-9) << k;
  }
}

TEST(PressureFitTest, RecoversOffGridDeadTimeAndTauWithHonestStdDev) {
  // Truth off the sample grid (dead times not multiples of 10 ms) and off the nominal values.
  const std::vector<double> tau = {0.042, 0.078, 0.0613};
  const std::vector<double> dead = {0.0287, 0.0523, 0.0151};
  TimeSeriesLog log = SyntheticValveLog(tau, dead, 300.0, 7);
  PressureFitResult fit = FitPressureDynamics({log});
  std::cout << fit.Report();
  ASSERT_EQ(fit.chambers.size(), 3u);
  for (int c = 0; c < 3; ++c) {
    const auto& f = fit.chambers[c];
    ASSERT_TRUE(f.excited);
    EXPECT_TRUE(f.converged);
    EXPECT_NEAR(f.tau_s, tau[c], 0.05 * tau[c]) << c;
    EXPECT_NEAR(f.dead_time_s, dead[c], 0.05 * dead[c]) << c;
    // Reported std devs are consistent with the actual errors: errors within 4σ, and σ is
    // not so large that it says nothing.
    EXPECT_LT(std::abs(f.tau_s - tau[c]), 4 * f.tau_std_s + 1e-12) << c;
    EXPECT_LT(std::abs(f.dead_time_s - dead[c]), 4 * f.dead_time_std_s + 1e-12) << c;
    EXPECT_LT(f.tau_std_s, 0.02 * tau[c]);
    EXPECT_LT(f.dead_time_std_s, 0.002);
    // Residual RMSE is the sensor noise.
    EXPECT_NEAR(f.rmse_pa, 300.0, 30.0);
    EXPECT_GT(f.pure_lag_rmse_pa, 1.3 * f.rmse_pa);
  }
}

// A bound far beyond the log (issue: 1e3 … 1e9 s scanned for minutes) fits as the log's own
// length does: a dead time longer than a piece shows in no residual.
TEST(PressureFitTest, ADeadTimeBoundBeyondTheLogIsTheLogsLength) {
  const std::vector<double> tau = {0.05, 0.07, 0.06};
  const std::vector<double> dead = {0.03, 0.05, 0.02};
  TimeSeriesLog log = SyntheticValveLog(tau, dead, 300.0, 11);
  PressureFitOptions huge;
  huge.max_dead_time_s = 1e9;
  const PressureFitResult fit = FitPressureDynamics({log}, huge);
  ASSERT_EQ(fit.chambers.size(), 3u);
  for (int c = 0; c < 3; ++c) {
    EXPECT_TRUE(fit.chambers[c].converged) << c;
    EXPECT_NEAR(fit.chambers[c].dead_time_s, dead[c], 0.005) << c;
    EXPECT_NEAR(fit.chambers[c].tau_s, tau[c], 0.005) << c;
  }
  PressureFitOptions bad;
  bad.max_dead_time_s = INFINITY;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("max_dead_time_s"));
}

TEST(PressureFitTest, RobustToOutliers) {
  const std::vector<double> tau = {0.06};
  const std::vector<double> dead = {0.04};
  TimeSeriesLog log = SyntheticValveLog(tau, dead, 200.0, 3);
  for (int k = 50; k < log.size(); k += 37) log.p_meas(k, 0) += 20000.0;  // sensor spikes
  PressureFitResult fit = FitPressureDynamics({log});
  EXPECT_NEAR(fit.chambers[0].tau_s, 0.06, 0.05 * 0.06);
  EXPECT_NEAR(fit.chambers[0].dead_time_s, 0.04, 0.05 * 0.04);
}

TEST(PressureFitTest, UnexcitedChamberIsReportedNotFitted) {
  TimeSeriesLog log = SyntheticValveLog({0.05, 0.05}, {0.03, 0.03}, 100.0, 1);
  log.p_cmd.col(1).setZero();
  PressureFitResult fit = FitPressureDynamics({log});
  EXPECT_TRUE(fit.chambers[0].excited);
  EXPECT_FALSE(fit.chambers[1].excited);
  EXPECT_NE(fit.chambers[1].message.find("not fitted"), std::string::npos);
}

const char kValveLog[] = SOFTMPC_SOURCE_DIR "/data/sopra/valve_step_log.csv";
const char kArmFile[] = SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml";

TEST(PressureFitTest, RealValveLogFitIsPinnedPerChamberAndBeatsPureLag) {
  TimeSeriesLog log = ReadLog(kValveLog);
  PressureFitResult fit = FitPressureDynamics({log});
  std::cout << "data/sopra/valve_step_log.csv\n" << fit.Report();
  ASSERT_EQ(fit.chambers.size(), 6u);
  // What the fit gives on this log (all samples). The fit is deterministic on a fixed file, so
  // the bands only absorb solver/platform round-off and tolerance: 0.5 ms on τ and T_d is 0.2-0.6
  // of the chambers' own standard errors (0.8-2.5 ms), 0.002 on the gain 2 of its (0.001). A
  // change of the model, the loss or the data handling that moves any chamber by half a standard
  // error fails here.
  const double tau[6] = {0.0492, 0.0481, 0.0484, 0.0481, 0.0414, 0.0520};
  const double dead[6] = {0.0484, 0.0558, 0.0385, 0.0530, 0.0440, 0.0494};
  const double gain[6] = {0.962, 0.972, 0.973, 0.967, 0.976, 0.968};
  for (const auto& f : fit.chambers) {
    const int c = f.chamber;
    ASSERT_TRUE(f.excited) << c;
    EXPECT_TRUE(f.converged) << c;
    EXPECT_NEAR(f.tau_s, tau[c], 5e-4) << c;
    EXPECT_NEAR(f.dead_time_s, dead[c], 5e-4) << c;
    EXPECT_NEAR(f.gain, gain[c], 2e-3) << c;
    EXPECT_GT(f.tau_std_s, 5e-4) << c;  // the bands above are below one standard error
    // Beats the pure lag on the fitted (robust) objective. Its plain RMSE is reported, not
    // asserted: the sample-rate ringing after each rise dominates it for some chambers.
    EXPECT_LT(f.robust_rms_pa, 0.97 * f.pure_lag_robust_rms_pa) << c;
  }
}

// config/arms/sopra.yaml's valves are τ = 0.06 s, T_d = 0.04 s, and its comment says they are the
// lab's round values, not the fit, and quotes the fit's ranges and mean delay. Checked here
// against the fit: the file's τ is not what the log gives for any chamber (more than 3 standard
// errors above every chamber), the comment's ranges are the fit's (to the quoted millisecond),
// and the file's delay τ + T_d matches the fitted mean delay to 10 % (the number the MPCs' dead
// time is built from, `input_delay_s: valves`).
TEST(PressureFitTest, ArmFileValvesAreNotTheFitAndItsCommentQuotesTheFit) {
  TimeSeriesLog log = ReadLog(kValveLog);
  PressureFitResult fit = FitPressureDynamics({log});
  const ArmParams arm = LoadArmParams(kArmFile);
  double tau_min = 1, tau_max = 0, dead_min = 1, dead_max = 0, mean_delay = 0;
  for (const auto& f : fit.chambers) {
    EXPECT_GT(arm.valves[f.chamber].tau_s - f.tau_s, 3 * f.tau_std_s) << f.chamber;
    tau_min = std::min(tau_min, f.tau_s), tau_max = std::max(tau_max, f.tau_s);
    dead_min = std::min(dead_min, f.dead_time_s), dead_max = std::max(dead_max, f.dead_time_s);
    mean_delay += (f.tau_s + f.dead_time_s) / fit.chambers.size();
  }
  std::ifstream in(kArmFile);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      text, m,
      std::regex(R"(lag ([0-9.]+)-([0-9.]+) s, dead time ([0-9.]+)-([0-9.]+) s\) with the same mean)"
                 R"( delay,\s*#?\s*lag \+ dead time = ([0-9.]+) s)")))
      << "the valves comment of config/arms/sopra.yaml changed: update this test";
  EXPECT_NEAR(std::stod(m[1]), tau_min, 5e-4);  // quoted to the millisecond
  EXPECT_NEAR(std::stod(m[2]), tau_max, 5e-4);
  EXPECT_NEAR(std::stod(m[3]), dead_min, 5e-4);
  EXPECT_NEAR(std::stod(m[4]), dead_max, 5e-4);
  EXPECT_NEAR(std::stod(m[5]), mean_delay, 5e-4);
  EXPECT_THAT(text, ::testing::Not(::testing::HasSubstr("fitted on\n# data/sopra/valve_step_log.csv")));
  const double arm_delay = arm.valves[0].tau_s + arm.valves[0].dead_time_s;
  EXPECT_NEAR(mean_delay, arm_delay, 0.1 * arm_delay);
}

TEST(PressureFitTest, HoldOutLastStepFitsEachChamberOnItsRiseAndValidatesOnItsFall) {
  TimeSeriesLog log = ReadLog(kValveLog);
  const ValveHoldout h = HoldOutLastStep({log}, PressureFitOptions().min_excitation_pa);
  std::cout << h.Describe({log});
  ASSERT_EQ(h.train.ranges.size(), 6u);
  ASSERT_EQ(h.validate.ranges.size(), 6u);
  for (int c = 0; c < 6; ++c) {
    ASSERT_EQ(h.steps[c].size(), 1u);
    EXPECT_EQ(h.steps[c][0], 2) << c;  // 0 → 300 mbar → 0
    const SampleRange tr = h.train.ranges[c][0], va = h.validate.ranges[c][0];
    // Disjoint and together the whole log: training first, the held-out samples after.
    EXPECT_EQ(tr.begin, 0) << c;
    EXPECT_EQ(tr.end, va.begin) << c;
    EXPECT_EQ(va.end, log.size()) << c;
    // The rise is in the training part, the fall in the held-out part.
    int rise = -1, fall = -1;
    for (int k = 1; k < log.size(); ++k) {
      if (log.p_cmd(k, c) > log.p_cmd(k - 1, c) + 1000) rise = k;
      if (log.p_cmd(k, c) < log.p_cmd(k - 1, c) - 1000) fall = k;
    }
    EXPECT_GT(rise, tr.begin + 10) << c;  // with samples before the rise
    EXPECT_LT(rise, tr.end) << c;
    EXPECT_GE(fall, va.begin) << c;
    EXPECT_LT(fall, va.end) << c;
    // Split in the middle of the plateau (to a sample): both parts hold ≈ 5 s of it.
    EXPECT_NEAR(log.time[va.begin], 0.5 * (log.time[rise] + log.time[fall]), 0.011) << c;
  }
}

// The validation metric is computed on samples the fit never used: garbage in every held-out
// sample leaves the fit bit for bit the same while the validation error moves, and garbage in
// every training sample moves the fit while the validation error of given valves stays bit for
// bit the same. Any overlap of the two sets, even a single sample, breaks one of the equalities.
TEST(PressureFitTest, HeldOutSamplesNeverReachTheFitAndTrainingSamplesNeverReachTheValidation) {
  const TimeSeriesLog clean = ReadLog(kValveLog);
  const ValveHoldout h = HoldOutLastStep({clean}, PressureFitOptions().min_excitation_pa);
  auto corrupt = [&](const ChamberSamples& which) {
    TimeSeriesLog log = clean;
    for (int c = 0; c < log.num_chambers(); ++c) {
      const SampleRange r = which.ranges[c][0];
      for (int k = r.begin; k < r.end; ++k) log.p_meas(k, c) += 5000.0 * std::sin(0.37 * k);
    }
    return log;
  };
  const TimeSeriesLog bad_held = corrupt(h.validate), bad_train = corrupt(h.train);
  const PressureFitResult fit = FitPressureDynamics({clean}, {}, h.train);
  const PressureFitResult fit_bad_held = FitPressureDynamics({bad_held}, {}, h.train);
  const PressureFitResult fit_bad_train = FitPressureDynamics({bad_train}, {}, h.train);
  std::vector<ValveParams> valves;
  for (const auto& f : fit.chambers) valves.push_back({f.tau_s, f.dead_time_s});
  const double delta = PressureFitOptions().huber_delta_pa;
  const ValveValidation v = ValidateValves({clean}, valves, delta, h.validate);
  const ValveValidation v_bad_held = ValidateValves({bad_held}, valves, delta, h.validate);
  const ValveValidation v_bad_train = ValidateValves({bad_train}, valves, delta, h.validate);
  for (int c = 0; c < 6; ++c) {
    EXPECT_EQ(fit_bad_held.chambers[c].tau_s, fit.chambers[c].tau_s) << c;
    EXPECT_EQ(fit_bad_held.chambers[c].dead_time_s, fit.chambers[c].dead_time_s) << c;
    EXPECT_EQ(fit_bad_held.chambers[c].gain, fit.chambers[c].gain) << c;
    EXPECT_EQ(fit_bad_held.chambers[c].samples, h.train.ranges[c][0].size()) << c;
    EXPECT_NE(fit_bad_train.chambers[c].tau_s, fit.chambers[c].tau_s) << c;
    EXPECT_EQ(v_bad_train.chambers[c].rmse_pa, v.chambers[c].rmse_pa) << c;
    EXPECT_EQ(v_bad_train.chambers[c].samples, h.validate.ranges[c][0].size()) << c;
    EXPECT_GT(v_bad_held.chambers[c].rmse_pa, v.chambers[c].rmse_pa + 1000) << c;
  }
}

// Fitted on each chamber's rise only, the valves predict the held-out falls worse than the arm
// file's round values: filling and exhausting differ (the rise's dead time is 0.025-0.047 s, the
// fall's 0.050-0.074 s, each a few 0.1-3 ms standard errors), which one lag + dead time per
// chamber cannot represent. Pinned so that the README's held-out numbers stay true: the fit is
// deterministic on the file, 2 % absorbs solver tolerance (a τ moved by one standard error moves
// the held-out RMSE by more).
TEST(PressureFitTest, RiseFitPredictsTheHeldOutFallsWorseThanTheArmFileBecauseFillAndExhaustDiffer) {
  const TimeSeriesLog log = ReadLog(kValveLog);
  const ValveHoldout h = HoldOutLastStep({log}, PressureFitOptions().min_excitation_pa);
  const PressureFitResult rise = FitPressureDynamics({log}, {}, h.train);
  const PressureFitResult fall = FitPressureDynamics({log}, {}, h.validate);
  std::cout << "fitted on the rises\n" << rise.Report() << "fitted on the falls\n" << fall.Report();
  std::vector<ValveParams> identified;
  for (const auto& f : rise.chambers) identified.push_back({f.tau_s, f.dead_time_s});
  const ArmParams arm = LoadArmParams(kArmFile);
  const double delta = PressureFitOptions().huber_delta_pa;
  const ValveValidation vi = ValidateValves({log}, identified, delta, h.validate);
  const ValveValidation vn = ValidateValves({log}, arm.valves, delta, h.validate);
  std::cout << "held-out RMSE: identified " << vi.rmse_pa << " Pa, arm file " << vn.rmse_pa
            << " Pa over " << vi.samples << " samples\n";
  for (int c = 0; c < 6; ++c) {
    const auto& r = rise.chambers[c];
    const auto& f = fall.chambers[c];
    ASSERT_TRUE(r.converged && f.converged) << c;
    EXPECT_GT(f.dead_time_s - r.dead_time_s,
              3 * std::hypot(f.dead_time_std_s, r.dead_time_std_s)) << c;
  }
  EXPECT_NEAR(vi.rmse_pa, 609.9, 0.02 * 609.9);
  EXPECT_NEAR(vn.rmse_pa, 387.8, 0.02 * 387.8);
  EXPECT_GT(vi.rmse_pa, 1.3 * vn.rmse_pa);
}

TEST(PressureFitTest, RicherCreepModelIsNestedAndBarelyHelpsOnTheRealLog) {
  TimeSeriesLog log = ReadLog(SOFTMPC_SOURCE_DIR "/data/sopra/valve_step_log.csv");
  PressureFitOptions o;
  o.fit_creep = true;
  PressureFitResult fit = FitPressureDynamics({log}, o);
  std::cout << fit.Report();
  for (const auto& f : fit.chambers) {
    ASSERT_TRUE(f.creep_fitted) << f.chamber;
    EXPECT_LE(f.creep_robust_rms_pa, f.robust_rms_pa * (1 + 1e-6)) << f.chamber;  // nested
    EXPECT_GT(f.creep_robust_rms_pa, 0.9 * f.robust_rms_pa) << f.chamber;         // < 10 % gain
    EXPECT_LT(f.creep_fraction, 0.1) << f.chamber;
  }
}

}  // namespace
}  // namespace softmpc

