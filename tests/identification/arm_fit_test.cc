#include "identification/arm_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "identification/excitation.h"
#include "identification/pressure_fit.h"
#include "identification/residual_correlation.h"
#include "identification/simulation.h"
#include "identification/smoothing.h"
#include "model/arm_data.h"
#include "tests/common/identification_fixtures.h"

namespace softmpc {
namespace {

ArmParams Nominal() { return LoadArmParams(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

// Truth off the defaults by up to ±30 %.
ArmParams Truth() {
  ArmParams p = Nominal();
  p.segments[0].stiffness_nm_per_rad *= 1.3;
  p.segments[1].stiffness_nm_per_rad *= 0.75;
  p.segments[0].damping_nms_per_rad *= 0.7;
  p.segments[1].damping_nms_per_rad *= 1.3;
  p.segments[0].actuation_gain_nm_per_pa *= 1.25;
  p.segments[1].actuation_gain_nm_per_pa *= 0.8;
  return p;
}

using testing::SimulatedRun;

TEST(SmoothingTest, DerivativesOfAPolynomialAreExact) {
  Eigen::VectorXd t(40);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(0.005, 0.015);
  t[0] = 0;
  for (int k = 1; k < 40; ++k) t[k] = t[k - 1] + u(rng);  // non-uniform sampling
  Eigen::MatrixXd y(40, 1);
  for (int k = 0; k < 40; ++k) y(k, 0) = 1 + 2 * t[k] - 3 * t[k] * t[k] + 0.5 * std::pow(t[k], 3);
  SmoothedSignal s = SmoothDerivatives(t, y);
  for (int k = 0; k < 40; ++k) {
    EXPECT_NEAR(s.value(k, 0), y(k, 0), 1e-10);
    EXPECT_NEAR(s.d1(k, 0), 2 - 6 * t[k] + 1.5 * t[k] * t[k], 1e-8);
    EXPECT_NEAR(s.d2(k, 0), -6 + 3 * t[k], 1e-6);
  }
}

TEST(ResidualCorrelationTest, WhiteNoiseGivesOneAndAr1GivesItsLongRunFactor) {
  std::mt19937 rng(4);
  std::normal_distribution<double> e(0, 1);
  std::vector<Eigen::VectorXd> white(40, Eigen::VectorXd(2000)), ar(40, Eigen::VectorXd(2000));
  const double rho = 0.6;
  for (int s = 0; s < 40; ++s) {
    double x = 0;
    for (int k = 0; k < 2000; ++k) {
      white[s][k] = e(rng);
      x = rho * x + e(rng);
      ar[s][k] = x;
    }
  }
  EXPECT_NEAR(CorrelationInflation(white, 20), 1.0, 0.1);
  // AR(1): ρ_k = ρ^k, so f = 1 + 2 Σ (1 − k/(L+1)) ρ^k (→ (1 + ρ)/(1 − ρ) = 4 as L grows).
  const int L = 40;
  double expected = 1;
  for (int k = 1; k <= L; ++k) expected += 2 * (1 - k / (L + 1.0)) * std::pow(rho, k);
  EXPECT_NEAR(CorrelationInflation(ar, L), expected, 0.1 * expected);
  EXPECT_DOUBLE_EQ(CorrelationInflation(ar, 0), 1.0);
}

TEST(ArmFitTest, RoundTripRecoversStiffnessDampingGainWithinFivePercent) {
  const ArmParams truth = Truth();
  TimeSeriesLog log = SimulatedRun(truth, 11, 20.0, 1e-3, 200.0);
  ArmFitOptions options;
  std::vector<std::string> progress;
  options.progress = [&](const std::string& line) { progress.push_back(line); };
  ArmFitResult fit = FitArmDynamics(Nominal(), {log}, options);
  std::cout << fit.Report();
  // The stages are announced in order (the fit without progress is the same: it only reads it).
  ASSERT_GE(progress.size(), 4u);
  const auto at = [&](const std::string& prefix) {
    return std::find_if(progress.begin(), progress.end(),
                        [&](const std::string& l) { return l.rfind(prefix, 0) == 0; }) -
           progress.begin();
  };
  const auto n = static_cast<std::ptrdiff_t>(progress.size());
  EXPECT_LT(at("equation-error fit"), at("output error, linearisation 1 of 2"));
  EXPECT_LT(at("output error, linearisation 1 of 2"), at("output error, linearisation 2 of 2"));
  EXPECT_LT(at("output error, linearisation 2 of 2"), n);
  EXPECT_EQ(progress.back(), "uncertainty (covariance of the last stage)");
  ASSERT_TRUE(fit.converged);
  ASSERT_TRUE(fit.covariance_ok);
  for (int s = 0; s < 2; ++s) {
    const auto& e = fit.segments[s];
    const auto& t = truth.segments[s];
    std::cout << "segment " << s << " rel. errors k " << e.stiffness / t.stiffness_nm_per_rad - 1
              << " d " << e.damping / t.damping_nms_per_rad - 1 << " a "
              << e.gain / t.actuation_gain_nm_per_pa - 1 << "\n";
    EXPECT_NEAR(e.stiffness, t.stiffness_nm_per_rad, 0.05 * t.stiffness_nm_per_rad);
    EXPECT_NEAR(e.damping, t.damping_nms_per_rad, 0.05 * t.damping_nms_per_rad);
    EXPECT_NEAR(e.gain, t.actuation_gain_nm_per_pa, 0.05 * t.actuation_gain_nm_per_pa);
    // Reported std devs are consistent with the actual errors.
    EXPECT_LT(std::abs(e.stiffness - t.stiffness_nm_per_rad), 4 * e.stiffness_std);
    EXPECT_LT(std::abs(e.damping - t.damping_nms_per_rad), 4 * e.damping_std);
    EXPECT_LT(std::abs(e.gain - t.actuation_gain_nm_per_pa), 4 * e.gain_std);
    EXPECT_LT(e.stiffness_std, 0.05 * t.stiffness_nm_per_rad);
    EXPECT_LT(e.damping_std, 0.05 * t.damping_nms_per_rad);
    EXPECT_LT(e.gain_std, 0.05 * t.actuation_gain_nm_per_pa);
  }
  // Held-out run: the identified model predicts better than the nominal one.
  TimeSeriesLog held_out = SimulatedRun(truth, 12, 8.0, 1e-3, 200.0);
  PredictionError nominal = MultiStepPredictionError(ArmModel::FromParams(Nominal()), {held_out});
  PredictionError fitted = MultiStepPredictionError(ArmModel::FromParams(fit.params), {held_out});
  std::cout << "held-out prediction RMSE nominal " << nominal.rmse_rad << " identified "
            << fitted.rmse_rad << " ratio " << fitted.rmse_rad / nominal.rmse_rad << "\n";
  EXPECT_LT(fitted.rmse_rad, 0.5 * nominal.rmse_rad);
}

TEST(ArmFitTest, RecoversChamberDirections) {
  ArmParams truth = Truth();
  const double deg = std::numbers::pi / 180;
  const double psi[2][3] = {{8 * deg, 125 * deg, 236 * deg}, {-5 * deg, 114 * deg, 247 * deg}};
  for (int s = 0; s < 2; ++s)
    for (int j = 0; j < 3; ++j)
      truth.segments[s].chamber_directions.col(j) << std::cos(psi[s][j]), std::sin(psi[s][j]);
  TimeSeriesLog log = SimulatedRun(truth, 13, 15.0, 1e-3, 200.0);
  ArmFitOptions o;
  o.fit_chamber_directions = true;
  ArmFitResult fit = FitArmDynamics(Nominal(), {log}, o);
  std::cout << fit.Report();
  ASSERT_TRUE(fit.converged);
  for (int s = 0; s < 2; ++s) {
    for (int j = 0; j < 3; ++j) {
      const double err = std::remainder(fit.segments[s].angles_rad[j] - psi[s][j], 2 * std::numbers::pi);
      EXPECT_LT(std::abs(err), 1 * deg) << s << " " << j;
      EXPECT_LT(std::abs(err), 4 * fit.segments[s].angles_std_rad[j] + 1e-4) << s << " " << j;
    }
    EXPECT_NEAR(fit.segments[s].stiffness, truth.segments[s].stiffness_nm_per_rad,
                0.05 * truth.segments[s].stiffness_nm_per_rad);
    EXPECT_NEAR(fit.segments[s].gain, truth.segments[s].actuation_gain_nm_per_pa,
                0.05 * truth.segments[s].actuation_gain_nm_per_pa);
  }
  // The written parameters carry the fitted C and are a valid arm.
  ArmModel identified = ArmModel::FromParams(fit.params);
  EXPECT_NEAR(identified.params().segments[0].chamber_directions(1, 0), std::sin(psi[0][0]), 0.02);
}

TEST(ArmFitTest, ContinuityResidualsAndFixedParametersWork) {
  const ArmParams truth = Truth();
  TimeSeriesLog log = SimulatedRun(truth, 14, 10.0, 1e-3, 200.0);
  ArmFitOptions o;
  o.continuity_weight = 1.0;     // true multiple shooting: windows tied by defect residuals
  o.fit_damping = false;         // damping held at the nominal value...
  ArmParams start = Nominal();
  for (int s = 0; s < 2; ++s) start.segments[s].damping_nms_per_rad = truth.segments[s].damping_nms_per_rad;
  ArmFitResult fit = FitArmDynamics(start, {log}, o);
  std::cout << fit.Report();
  ASSERT_TRUE(fit.usable);
  for (int s = 0; s < 2; ++s) {
    // ...and returned untouched, with zero reported uncertainty.
    EXPECT_DOUBLE_EQ(fit.params.segments[s].damping_nms_per_rad, truth.segments[s].damping_nms_per_rad);
    EXPECT_EQ(fit.segments[s].damping_std, 0.0);
    EXPECT_NEAR(fit.segments[s].stiffness, truth.segments[s].stiffness_nm_per_rad,
                0.05 * truth.segments[s].stiffness_nm_per_rad);
    EXPECT_NEAR(fit.segments[s].gain, truth.segments[s].actuation_gain_nm_per_pa,
                0.05 * truth.segments[s].actuation_gain_nm_per_pa);
  }
}

// The report shows chamber j's angle within 180 deg of the default 120·j, with the spacing, and no
// standard deviation where the covariance failed (it printed -247.05 deg for 112.95, and "(0)").
TEST(ArmFitTest, ReportWrapsChamberAnglesAndSaysWhenNoStdIsKnown) {
  ArmFitResult fit;
  fit.angles_fitted = true;
  fit.covariance_ok = false;
  SegmentEstimate e;
  e.stiffness = 0.4, e.damping = 0.03, e.gain = 7e-6;
  const double rad = std::numbers::pi / 180;
  e.angles_rad << -4 * rad, -130.38 * rad, -247.05 * rad;
  fit.segments = {e};
  const std::string report = fit.Report();
  EXPECT_NE(report.find("chamber angles deg: -4.00 (n/a), 229.62 (n/a), 112.95 (n/a); spacing "
                        "126.4, 116.7, 117.0"),
            std::string::npos)
      << report;
  EXPECT_EQ(report.find("(0)"), std::string::npos) << report;
  EXPECT_EQ(report.find("-247.05"), std::string::npos) << report;
  fit.covariance_ok = true;
  fit.segments[0].stiffness_std = 0.01;
  fit.segments[0].angles_std_rad << 1 * rad, 2 * rad, 3 * rad;
  const std::string with_std = fit.Report();
  EXPECT_NE(with_std.find("(     0.01)"), std::string::npos) << with_std;
  EXPECT_NE(with_std.find("229.62 (2.00)"), std::string::npos) << with_std;
  fit.angles_fitted = false;
  EXPECT_EQ(fit.Report().find("chamber angles"), std::string::npos);
}

TEST(ArmFitTest, RejectsLogsThatDoNotMatchTheArm) {
  TimeSeriesLog log = SimulatedRun(Truth(), 15, 2.0, 1e-3, 200.0);
  TimeSeriesLog wrong_q = log;
  wrong_q.q = log.q.leftCols(2);
  EXPECT_THROW(FitArmDynamics(Nominal(), {wrong_q}), std::invalid_argument);
  TimeSeriesLog no_q = log;
  no_q.q.resize(0, 0);
  EXPECT_THROW(FitArmDynamics(Nominal(), {no_q}), std::invalid_argument);
  ArmFitOptions bad;
  bad.window_s = 0;
  EXPECT_THROW(FitArmDynamics(Nominal(), {log}, bad), std::invalid_argument);
}

}  // namespace
}  // namespace softmpc
