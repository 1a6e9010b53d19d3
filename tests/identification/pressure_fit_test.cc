#include "identification/pressure_fit.h"
#include "model/arm_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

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

TEST(PressureFitTest, RealValveLogSixChambersPlausibleAndBeatPureLag) {
  TimeSeriesLog log = ReadLog(SOFTMPC_SOURCE_DIR "/data/sopra/valve_step_log.csv");
  PressureFitResult fit = FitPressureDynamics({log});
  std::cout << "data/sopra/valve_step_log.csv\n" << fit.Report();
  ASSERT_EQ(fit.chambers.size(), 6u);
  // Bands around what the fit gives on this log (τ 0.041–0.052 s, δ 0.039–0.056 s, gain
  // 0.962–0.976, standard errors ≤ 2.5 ms and 0.001): a change to the model or the fit that moves
  // a chamber by several standard errors fails here.
  double mean_delay = 0;
  for (const auto& f : fit.chambers) {
    ASSERT_TRUE(f.excited) << f.chamber;
    EXPECT_TRUE(f.converged) << f.chamber;
    EXPECT_GE(f.tau_s, 0.035) << f.chamber;
    EXPECT_LE(f.tau_s, 0.06) << f.chamber;
    EXPECT_GE(f.dead_time_s, 0.03) << f.chamber;
    EXPECT_LE(f.dead_time_s, 0.065) << f.chamber;
    EXPECT_NEAR(f.gain, 0.97, 0.02) << f.chamber;
    mean_delay += (f.tau_s + f.dead_time_s) / fit.chambers.size();
    // Beats the pure lag on the fitted (robust) objective. Its plain RMSE is reported, not
    // asserted: the sample-rate ringing after each rise dominates it for some chambers.
    EXPECT_LT(f.robust_rms_pa, 0.97 * f.pure_lag_robust_rms_pa) << f.chamber;
  }
  // config/arms/sopra.yaml's valves (τ 0.06 s, δ 0.04 s) split the delay differently from the
  // fit, but delay a command by the same δ + τ on average (0.096 s fitted, 0.10 s in the file):
  // the number the MPCs' dead time is built from (`input_delay_s: valves`).
  const ArmParams arm = LoadArmParams(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  const double arm_delay = arm.valves[0].tau_s + arm.valves[0].dead_time_s;
  EXPECT_NEAR(mean_delay, arm_delay, 0.1 * arm_delay);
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
