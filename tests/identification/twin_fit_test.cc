// The twin's fits (identification/twin_fit.h) recover known parameters from synthetic data made
// by the twin's model through code written here independently of the fit's.
#include "identification/twin_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <algorithm>

#include "common/coloured_noise.h"
#include "identification/simulation.h"
#include "model/arm_model.h"
#include "model/kinematics.h"
#include "model/residual_model.h"
#include "tests/common/arm_fixtures.h"
#include "tests/common/identification_fixtures.h"

namespace softmpc {
namespace {

// (a) ------------------------------------------------------------------------------------------

// One chamber of a valve log on the 0.01 s grid: 0 -> level at t_up, -> 0 at t_down. The lead
// from the closed form of the low-pass of a step (f = C (1 - e^(-(t - t_up)/tau_o)), then
// decaying from its value at t_down), the dead time and lag by exact 0.1 ms sub-steps of the
// delayed, held delivered pressure.
Eigen::VectorXd SyntheticChamber(const Eigen::VectorXd& t, double level, double t_up,
                                 double t_down, const ValveResponse& v, Eigen::VectorXd* cmd) {
  const double h = 0.01;
  const int n = static_cast<int>(t.size());
  cmd->resize(n);
  std::vector<double> delivered(n);
  const double f_down = level * (1 - std::exp(-(t_down - t_up) / v.overshoot_time_s));
  for (int j = 0; j < n; ++j) {
    const double tj = t[j] + 1e-12;
    const double c = tj >= t_up && tj < t_down ? level : 0.0;
    (*cmd)[j] = c;
    double f = 0;
    if (tj >= t_up && tj < t_down) f = level * (1 - std::exp(-(t[j] - t_up) / v.overshoot_time_s));
    if (tj >= t_down) f = f_down * std::exp(-(t[j] - t_down) / v.overshoot_time_s);
    delivered[j] = std::clamp(v.gain * (c + v.overshoot * (c - f)), 0.0, v.saturation_pa);
  }
  Eigen::VectorXd y(n);
  const double sub = 1e-4;
  double p = 0, time = t[0];
  y[0] = 0;
  for (int k = 1; k < n; ++k) {
    while (time < t[k] - 1e-12) {
      const double mid = time + 0.5 * sub - v.dead_time_s;
      const int j = static_cast<int>(std::floor((mid - t[0]) / h));
      const double u = j < 0 ? 0.0 : delivered[std::min(j, n - 1)];
      p = u + (p - u) * std::exp(-sub / v.tau_s);
      time += sub;
    }
    y[k] = p;
  }
  return y;
}

TEST(TwinFitTest, ValveResponseRecoversLeadDeadTimeAndLag) {
  const std::vector<ValveResponse> truth = {{0.045, 0.043, 0.3, 0.08, 0.97, 65000},
                                            {0.06, 0.027, 0.15, 0.2, 1.02, 65000}};
  const int n = 800;  // 8 s at 100 Hz
  TimeSeriesLog log;
  log.source = "synthetic valve log";
  log.time = Eigen::VectorXd::LinSpaced(n, 0.0, (n - 1) * 0.01);
  log.p_cmd.resize(n, 2);
  log.p_meas.resize(n, 2);
  log.piece_starts = {0};
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 30.0);
  for (int c = 0; c < 2; ++c) {
    Eigen::VectorXd cmd;
    const Eigen::VectorXd y = SyntheticChamber(log.time, 30000, 0.5 + 4 * c, 2.5 + 4 * c, truth[c], &cmd);
    log.p_cmd.col(c) = cmd;
    for (int k = 0; k < n; ++k) log.p_meas(k, c) = y[k] + noise(rng);
  }
  // The fit's own simulation agrees with the independent one (no noise).
  {
    Eigen::VectorXd cmd;
    const Eigen::VectorXd y = SyntheticChamber(log.time, 30000, 0.5, 2.5, truth[0], &cmd);
    const Eigen::VectorXd s = SimulateValveResponse(log.time, cmd, 0.0, truth[0]);
    EXPECT_LT((s - y).cwiseAbs().maxCoeff(), 60.0);
  }
  const TwinValveFit fit = FitTwinValves({log}, 65000);
  ASSERT_EQ(fit.chambers.size(), 2u);
  for (int c = 0; c < 2; ++c) {
    const auto& f = fit.chambers[c];
    ASSERT_TRUE(f.excited && f.converged) << f.message;
    EXPECT_NEAR(f.valve.tau_s, truth[c].tau_s, 0.05 * truth[c].tau_s) << c;
    EXPECT_NEAR(f.valve.dead_time_s, truth[c].dead_time_s, 0.003) << c;
    EXPECT_NEAR(f.valve.overshoot, truth[c].overshoot, 0.02) << c;
    EXPECT_NEAR(f.valve.overshoot_time_s, truth[c].overshoot_time_s,
                0.15 * truth[c].overshoot_time_s) << c;
    EXPECT_NEAR(f.valve.gain, truth[c].gain, 0.005) << c;
    EXPECT_FALSE(f.saturation_reached);
    EXPECT_EQ(f.valve.saturation_pa, 65000);
    // The lead explains the overshoot the first-order model cannot.
    EXPECT_LT(f.rise_rms_pa, 0.5 * f.fopdt_rise_rms_pa) << c;
  }
  EXPECT_NE(fit.Report().find("not identifiable"), std::string::npos);
}

// (b) ------------------------------------------------------------------------------------------

TimeSeriesLog SmoothMotion(int n, double dt, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.2 * dt, 0.2 * dt);
  TimeSeriesLog log;
  log.source = "synthetic q";
  log.time.resize(n);
  log.q.resize(n, 2);
  for (int k = 0; k < n; ++k) {
    const double t = k * dt + jitter(rng);
    log.time[k] = t;
    log.q(k, 0) = 0.3 * std::sin(2 * M_PI * 0.2 * t) + 0.1 * std::sin(2 * M_PI * 0.4 * t + 1);
    log.q(k, 1) = 0.2 * std::cos(2 * M_PI * 0.15 * t) - 0.3;
  }
  log.piece_starts = {0};
  return log;
}

TEST(TwinFitTest, QNoiseRecoversWhiteNoiseAfterTheSmootherCorrection) {
  TimeSeriesLog log = SmoothMotion(6000, 0.05, 5);
  const double sigma[2] = {0.002, 0.005};
  std::mt19937 rng(11);
  std::normal_distribution<double> n01;
  for (int k = 0; k < log.size(); ++k)
    for (int i = 0; i < 2; ++i) log.q(k, i) += sigma[i] * n01(rng);
  SmoothingOptions narrow;
  narrow.half_window_s = 0;
  const QNoiseEstimate e = EstimateQNoise({log}, narrow, 0.2);
  // 6000 samples: the relative std of σ̂ is about 1-2 %; the uncorrected RMS is ~35 % low.
  for (int i = 0; i < 2; ++i) EXPECT_NEAR(e.sigma_rad[i], sigma[i], 0.06 * sigma[i]) << i;
  EXPECT_LT(e.variance_factor, 0.7);
}

TEST(TwinFitTest, DropoutsFromRepeatedRowsRecoverRateAndMean) {
  const double dt = 0.05, rate = 0.2, mean = 0.08, total = 4000;
  const int n = static_cast<int>(total / dt);
  TimeSeriesLog log = SmoothMotion(n, dt, 7);
  std::mt19937 rng(13);
  std::normal_distribution<double> n01;
  for (int k = 0; k < n; ++k) log.q(k, 0) += 1e-3 * n01(rng);  // no accidental repeats
  for (int k = 0; k < n; ++k) log.time[k] = k * dt;
  std::exponential_distribution<double> gap(rate), length(1 / mean);
  int events = 0;
  for (double s = gap(rng); s < total; s += gap(rng)) {
    const double e = s + length(rng);
    int k = static_cast<int>(std::ceil(s / dt));
    const int last = k - 1;
    if (last < 0) continue;
    for (; k < n && log.time[k] < e; ++k) log.q.row(k) = log.q.row(last);
    ++events;
  }
  const DropoutEstimate d = EstimateDropouts({log});
  // ~800 events, a quarter of them shorter than one interval and never seen in a row: a count of
  // the runs would be ~25 % low in rate and ~35 % high in mean.
  EXPECT_EQ(d.gap_events, 0);
  EXPECT_GT(d.repeat_events, 0);
  EXPECT_NEAR(d.rate_hz, rate, 0.12 * rate) << d.basis;
  EXPECT_NEAR(d.mean_s, mean, 0.12 * mean) << d.basis;
}

// (c) ------------------------------------------------------------------------------------------

TEST(TwinFitTest, DisturbanceFitRecoversStdAndCorrelationTime) {
  const ArmModel model =
      ArmModel::FromParams(LoadArmParams(SOFTMPC_SOURCE_DIR "/config/arms/sopra_identified.yaml"));
  const int nc = model.num_chambers(), nq = model.nq();
  // A 60 s fine-grid run with random pressure steps (held 1.5 s) and a known disturbance.
  const double fine = 0.01, total = 60;
  const int nf = static_cast<int>(total / fine) + 1;
  TimeSeriesLog fine_log;
  fine_log.source = "fine";
  fine_log.time = Eigen::VectorXd::LinSpaced(nf, 0.0, (nf - 1) * fine);
  fine_log.p_cmd.resize(nf, nc);
  fine_log.piece_starts = {0};
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> level(0.0, 30000.0);
  for (int c = 0; c < nc; ++c) {
    double v = level(rng);
    for (int k = 0; k < nf; ++k) {
      if (k % 150 == 0 && k > 0) v = level(rng);
      fine_log.p_cmd(k, c) = v;
    }
  }
  const Eigen::MatrixXd p = ActualChamberPressures(fine_log, model.params());
  ColouredNoiseOptions no;
  no.std = Eigen::VectorXd::Zero(nq);
  no.std[0] = 0.01;
  no.std[2] = 0.002;
  no.correlation_time_s = Eigen::VectorXd::Constant(nq, 0.3);
  no.step_s = 0.01;
  no.seed = 987;
  ColouredNoise noise(no);
  GeneralisedForce force = [&](double t, Eigen::VectorXd* d) {
    noise.AdvanceTo(t);
    *d = noise.value();
  };
  ArmData data = model.MakeData();
  Eigen::MatrixXd q, dq;
  ASSERT_TRUE(SimulateArm(model, data, fine_log.time, p, 0, nf, Eigen::VectorXd::Zero(nq),
                          Eigen::VectorXd::Zero(nq), SimulationOptions{}, &q, &dq, force));
  // Logged at 20 Hz (every 5th fine sample), with the commands, as the lab's logs.
  TimeSeriesLog log;
  log.source = "synthetic real log";
  const int n = (nf - 1) / 5 + 1;
  log.time.resize(n);
  log.q.resize(n, nq);
  log.p_cmd.resize(n, nc);
  for (int k = 0; k < n; ++k) {
    log.time[k] = fine_log.time[5 * k];
    log.q.row(k) = q.row(5 * k);
    log.p_cmd.row(k) = fine_log.p_cmd.row(5 * k);
  }
  log.piece_starts = {0};
  DisturbanceFitOptions o;
  o.channels = {0, 2};
  o.tau_grid_s = {0.05, 0.15, 0.5, 1.5};
  o.seeds = 1;
  o.verify_seeds = 1;
  const DisturbanceFit fit = FitDisturbance(model, {log}, Eigen::VectorXd(), o);
  std::cout << fit.Report();
  EXPECT_GT(fit.windows, 50);
  EXPECT_NEAR(std::log(fit.std_nm[0] / 0.01), 0.0, std::log(1.4));
  EXPECT_NEAR(std::log(fit.std_nm[2] / 0.002), 0.0, std::log(1.4));
  EXPECT_NEAR(std::log(fit.correlation_time_s[0] / 0.3), 0.0, std::log(2.5));
  EXPECT_NEAR(std::log(fit.correlation_time_s[2] / 0.3), 0.0, std::log(2.5));
  EXPECT_EQ(fit.std_nm[1], 0.0);
  // The joint simulation at the fit reproduces the real curve at 0.5 s within 30 %.
  for (int i : {0, 2})
    EXPECT_NEAR(std::log(fit.twin_rms_rad(2, i) / fit.real_rms_rad(2, i)), 0.0, std::log(1.3));
}


// The tip offset: logs whose tip is the kinematics of their q plus a known quadratic in q plus a
// first-order coloured noise per axis (made here by its own recursion on the log's grid) give
// back the quadratic, the noise's σ and its correlation time.
TEST(TwinFitTest, TipOffsetRecoversTheQuadraticAndTheColouredRest) {
  const ArmModel arm = testing::ShippedArm("sopra_identified.yaml");
  ArmData data = arm.MakeData();
  const double dt = 1.0 / 15;
  const Eigen::Vector3d sigma(0.005, 0.007, 0.004), tau(0.15, 0.3, 0.1);
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  Eigen::MatrixXd truth(3, 15);
  for (int a = 0; a < 3; ++a)
    for (int f = 0; f < 15; ++f) truth(a, f) = 0.02 * std::sin(1.0 + 3 * a + 0.7 * f);
  std::vector<TimeSeriesLog> logs;
  for (int l = 0; l < 2; ++l) {
    TimeSeriesLog log;
    const int n = 3000;
    log.time.resize(n);
    log.q.resize(n, 4);
    log.tip.resize(n, 3);
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    for (int k = 0; k < n; ++k) {
      const double t = k * dt;
      log.time[k] = t;
      for (int i = 0; i < 4; ++i)
        log.q(k, i) = 0.3 * std::sin(2 * M_PI * (0.05 + 0.031 * i + 0.013 * l) * t + i) +
                      0.1 * std::sin(2 * M_PI * 0.23 * t + 2 * i);
      const Eigen::VectorXd q = log.q.row(k).transpose();
      Kinematics(arm, data, q);
      for (int a = 0; a < 3; ++a) {
        const double c = std::exp(-dt / tau[a]);
        e[a] = k == 0 ? sigma[a] * n01(rng) : c * e[a] + std::sqrt(1 - c * c) * sigma[a] * n01(rng);
      }
      log.tip.row(k) = (data.tip + truth * QuadraticFeatures(q) + e).transpose();
    }
    log.piece_starts = {0};
    logs.push_back(log);
  }
  const TipOffsetFit fit = FitTipOffset(arm, logs);
  ASSERT_EQ(fit.coefficients.rows(), 3);
  ASSERT_EQ(fit.coefficients.cols(), 15);
  EXPECT_EQ(fit.samples, 6000);
  // g where the logs went, against the truth: RMS well inside the noise (15 coefficients on
  // ~6000 samples of noise correlated over 0.1-0.3 s: a few hundred independent ones).
  Eigen::Vector3d ss = Eigen::Vector3d::Zero();
  for (int k = 0; k < logs[0].size(); ++k) {
    const Eigen::VectorXd f = QuadraticFeatures(logs[0].q.row(k).transpose());
    ss += ((fit.coefficients - truth) * f).cwiseAbs2();
  }
  const Eigen::Vector3d rms = (ss / logs[0].size()).cwiseSqrt();
  for (int a = 0; a < 3; ++a) {
    EXPECT_LT(rms[a], 0.3 * sigma[a]) << a;
    EXPECT_NEAR(fit.std_m[a], sigma[a], 0.08 * sigma[a]) << a;
    EXPECT_NEAR(fit.correlation_time_s[a], tau[a], 0.2 * tau[a]) << a;
  }
}

// Logs whose q is the true q plus white noise σ_i and whose tip is the true q's tip plus a
// quadratic offset and a coloured rest that swings at about 2 Hz as the real logs' rest does (a
// second-order autoregression with poles 0.85 e^(±iω), ω = 2π 1.8 Hz / 15 Hz; its stationary
// variance in closed form), written here, not with the fit's code, the arm moving up to 2 Hz as the
// real runs swing. The split of the rest gives back σ (its scale, on a shape three times σ as the
// smoothing estimate's upper bound would give it) and the coloured part's σ; without q noise it
// finds little.
std::vector<TimeSeriesLog> MakeNoisyTipLogs(const ArmModel& arm, const Eigen::Vector4d& q_sigma,
                                            const Eigen::Vector3d& c_sigma, unsigned seed) {
  ArmData data = arm.MakeData();
  const double dt = 1.0 / 15;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01;
  Eigen::MatrixXd truth(3, 15);
  for (int a = 0; a < 3; ++a)
    for (int f = 0; f < 15; ++f) truth(a, f) = 0.02 * std::sin(2.0 + 3 * a + 0.7 * f);
  std::vector<TimeSeriesLog> out;
  for (int l = 0; l < 3; ++l) {
    TimeSeriesLog log;
    const int n = 4000;
    log.time.resize(n);
    log.q.resize(n, 4);
    log.tip.resize(n, 3);
    const double r = 0.85, w = 2 * M_PI * 1.8 * dt;
    const double a1 = 2 * r * std::cos(w), a2 = -r * r;
    // γ0 = σe² (1 − a2) / ((1 + a2)((1 − a2)² − a1²)) of c_k = a1 c_k-1 + a2 c_k-2 + e_k.
    const double gain = std::sqrt((1 - a2) / ((1 + a2) * ((1 - a2) * (1 - a2) - a1 * a1)));
    Eigen::Vector3d c1 = Eigen::Vector3d::Zero(), c2 = Eigen::Vector3d::Zero();
    for (int k = -200; k < 0; ++k)   // to stationarity
      for (int a = 0; a < 3; ++a) {
        const double next = a1 * c1[a] + a2 * c2[a] + c_sigma[a] / gain * n01(rng);
        c2[a] = c1[a], c1[a] = next;
      }
    for (int k = 0; k < n; ++k) {
      const double t = k * dt;
      log.time[k] = t;
      Eigen::VectorXd q(4);
      // The arm's own motion, up to 2 Hz, as the real runs swing.
      for (int i = 0; i < 4; ++i)
        q[i] = 0.3 * std::sin(2 * M_PI * (0.05 + 0.031 * i + 0.013 * l) * t + i) +
               0.03 * std::sin(2 * M_PI * (1.9 + 0.1 * i) * t + 2 * i);
      Kinematics(arm, data, q);
      for (int a = 0; a < 3; ++a) {
        const double next = a1 * c1[a] + a2 * c2[a] + c_sigma[a] / gain * n01(rng);
        c2[a] = c1[a], c1[a] = next;
      }
      log.tip.row(k) = (data.tip + truth * QuadraticFeatures(q) + c1).transpose();
      for (int i = 0; i < 4; ++i) log.q(k, i) = q[i] + q_sigma[i] * n01(rng);
    }
    log.piece_starts = {0};
    out.push_back(log);
  }
  return out;
}

TEST(TwinFitTest, TheTipOffsetsRestGivesTheQNoiseApartFromItsColouredPart) {
  const ArmModel arm = testing::ShippedArm("sopra_identified.yaml");
  const Eigen::Vector4d q_sigma(0.008, 0.006, 0.012, 0.016);
  const Eigen::Vector3d c_sigma(0.004, 0.005, 0.003);
  const std::vector<TimeSeriesLog> noisy = MakeNoisyTipLogs(arm, q_sigma, c_sigma, 11);
  const Eigen::VectorXd shape = 3.0 * q_sigma;
  const TipOffsetFit fit = FitTipOffset(arm, noisy, 0.2, shape);
  ASSERT_EQ(fit.q_noise_rad.size(), 4);
  // 12000 samples: the σ² regression and the lag covariances carry a few per cent of noise.
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(fit.q_noise_rad[i], q_sigma[i], 0.2 * q_sigma[i]) << i;
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(fit.coloured_std_m[a], c_sigma[a], 0.1 * c_sigma[a]) << a;
    // The rest's lag-one autocorrelation: the process's γ1/γ0 = a1 / (1 − a2), 0.72 here.
    EXPECT_NEAR(fit.rest_autocorrelation(a, 1), 0.72 * fit.coloured_std_m[a] * fit.coloured_std_m[a] /
                                                    (fit.std_m[a] * fit.std_m[a]), 0.05) << a;
    // The whole rest is larger than its coloured part by the q noise's share.
    EXPECT_GT(fit.std_m[a], fit.coloured_std_m[a]) << a;
  }

  // Without q noise little is found: the lag covariances' sampling error leaves a floor of a
  // few per cent of the coloured part's variance, well under the white part the noise made.
  const std::vector<TimeSeriesLog> clean =
      MakeNoisyTipLogs(arm, Eigen::Vector4d::Zero(), c_sigma, 12);
  const TipOffsetFit none = FitTipOffset(arm, clean, 0.2, shape);
  for (int a = 0; a < 3; ++a) {
    EXPECT_LT(none.white_rms_m[a], 0.5 * fit.white_rms_m[a]) << a;
    EXPECT_LT(none.white_rms_m[a] * none.white_rms_m[a],
              0.05 * none.coloured_std_m[a] * none.coloured_std_m[a]) << a;
  }
  std::cout << "white part of the rest (mm): with q noise "
            << 1e3 * fit.white_rms_m.transpose() << ", without " << 1e3 * none.white_rms_m.transpose()
            << "\n";
}

// Logs of four runs of an arm whose stiffness differs from run to run by known factors (the
// simulated runs of the arm fit's tests): each log's own fit gives its run's stiffness back, and
// the written σ is the spread of the runs' ln k; runs of one arm give next to none.
TEST(TwinFitTest, TheArmVariationIsTheSpreadOfTheLogsOwnStiffness) {
  const ArmParams arm = LoadArmParams(testing::ShippedArmFile("sopra.yaml"));
  const double f0[] = {0.9, 1.0, 1.12, 0.95}, f1[] = {1.1, 0.9, 1.0, 1.2};
  std::vector<TimeSeriesLog> varied, same;
  for (int l = 0; l < 4; ++l) {
    ArmParams truth = arm;
    truth.segments[0].stiffness_nm_per_rad *= f0[l];
    truth.segments[1].stiffness_nm_per_rad *= f1[l];
    varied.push_back(testing::SimulatedRun(truth, 21 + l, 12.0, 1e-3, 200.0));
    varied.back().source = "run" + std::to_string(l);
    same.push_back(testing::SimulatedRun(arm, 31 + l, 12.0, 1e-3, 200.0));
  }
  const ArmVariationFit fit = FitArmVariation(arm, varied, ArmFitOptions{});
  std::cout << fit.Report();
  ASSERT_EQ(fit.logs.size(), 4u);
  ASSERT_TRUE(fit.skipped.empty());
  Eigen::MatrixXd truth_lk(4, 2);
  for (int l = 0; l < 4; ++l) {
    truth_lk(l, 0) = std::log(f0[l]);
    truth_lk(l, 1) = std::log(f1[l]);
    for (int s = 0; s < 2; ++s)
      EXPECT_NEAR(fit.stiffness(l, s),
                  std::exp(truth_lk(l, s)) * arm.segments[s].stiffness_nm_per_rad,
                  0.02 * arm.segments[s].stiffness_nm_per_rad) << l << " " << s;
  }
  for (int s = 0; s < 2; ++s) {
    const Eigen::ArrayXd d = truth_lk.col(s).array() - truth_lk.col(s).mean();
    const double truth_sd = std::sqrt(d.square().sum() / 3);
    EXPECT_NEAR(fit.log_std[s], truth_sd, 0.15 * truth_sd) << s;
    EXPECT_LT(fit.within_log_std[s], 0.2 * truth_sd) << s;
  }
  const ArmVariationFit none = FitArmVariation(arm, same, ArmFitOptions{});
  for (int s = 0; s < 2; ++s) EXPECT_LT(none.log_std[s], 0.01) << s;
  EXPECT_THROW(FitArmVariation(arm, {varied[0]}, ArmFitOptions{}), std::invalid_argument);
}

}  // namespace
}  // namespace softmpc
