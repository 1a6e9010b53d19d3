// ColouredNoise: the sample statistics of long runs (variance, autocorrelation at several lags)
// within their confidence bands, and a restored process continuing exactly.
#include "common/coloured_noise.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace softmpc {
namespace {

ColouredNoiseOptions TwoChannels() {
  ColouredNoiseOptions o;
  o.std = Eigen::Vector2d(0.02, 0.5);
  o.correlation_time_s = Eigen::Vector2d(0.05, 0.4);
  o.step_s = 0.01;
  o.seed = 7;
  return o;
}

std::vector<Eigen::VectorXd> Sample(ColouredNoise& noise, int steps) {
  std::vector<Eigen::VectorXd> out;
  for (int k = 0; k < steps; ++k) {
    noise.AdvanceTo(k * noise.options().step_s);
    out.push_back(noise.value());
  }
  return out;
}

TEST(ColouredNoise, VarianceAndAutocorrelationMatchTheProcess) {
  const ColouredNoiseOptions o = TwoChannels();
  ColouredNoise noise(o);
  const int n = 400000;
  const std::vector<Eigen::VectorXd> d = Sample(noise, n);
  for (int i = 0; i < 2; ++i) {
    const double a = std::exp(-o.step_s / o.correlation_time_s[i]);
    double mean = 0;
    for (const auto& v : d) mean += v[i];
    mean /= n;
    double var = 0;
    for (const auto& v : d) var += (v[i] - mean) * (v[i] - mean);
    var /= n;
    // Effective number of independent samples of an AR(1): n (1 − a)/(1 + a); the sample
    // variance's relative standard error is about √(2/n_eff). Band: 4 standard errors.
    const double n_eff = n * (1 - a) / (1 + a);
    const double rel_se = std::sqrt(2.0 / n_eff);
    EXPECT_NEAR(var / (o.std[i] * o.std[i]), 1.0, 4 * rel_se) << "channel " << i;
    EXPECT_NEAR(mean, 0.0, 4 * o.std[i] / std::sqrt(n_eff)) << "channel " << i;
    for (int lag : {1, 5, 20}) {
      double c = 0;
      for (int k = 0; k + lag < n; ++k) c += (d[k][i] - mean) * (d[k + lag][i] - mean);
      c /= (n - lag) * var;
      const double expected = std::pow(a, lag);
      // Bartlett's standard error of an autocorrelation estimate of an AR(1) at lag m, bounded
      // by √((1 + a²)/(1 − a²)/n); 4 of them.
      const double se = std::sqrt((1 + a * a) / (1 - a * a) / n);
      EXPECT_NEAR(c, expected, 4 * se) << "channel " << i << " lag " << lag;
    }
  }
}

TEST(ColouredNoise, RestoredStateContinuesExactly) {
  ColouredNoise a(TwoChannels());
  Sample(a, 123);
  std::vector<double> state;
  a.AppendState(&state);
  const std::vector<Eigen::VectorXd> after = [&] {
    std::vector<Eigen::VectorXd> v;
    for (int k = 123; k < 200; ++k) {
      a.AdvanceTo(k * 0.01);
      v.push_back(a.value());
    }
    return v;
  }();
  ColouredNoise b(TwoChannels());
  int pos = 0;
  b.ReadState(Eigen::Map<const Eigen::VectorXd>(state.data(), state.size()), &pos);
  EXPECT_EQ(pos, static_cast<int>(state.size()));
  for (int k = 123; k < 200; ++k) {
    b.AdvanceTo(k * 0.01);
    EXPECT_EQ(b.value(), after[k - 123]) << "index " << k;
  }
}

TEST(ColouredNoise, SeedsDifferAndHoldsBetweenGridPoints) {
  ColouredNoiseOptions o = TwoChannels();
  ColouredNoise a(o);
  o.seed = 8;
  ColouredNoise b(o);
  EXPECT_NE(a.value(), b.value());
  a.AdvanceTo(0.034);
  EXPECT_EQ(a.index(), 3);
  const Eigen::VectorXd held = a.value();
  a.AdvanceTo(0.0399);
  EXPECT_EQ(a.value(), held);
  a.AdvanceTo(0.04);
  EXPECT_EQ(a.index(), 4);
}

TEST(ColouredNoise, RefusesBadOptionsAndStates) {
  ColouredNoiseOptions o = TwoChannels();
  o.correlation_time_s[1] = 0;
  EXPECT_THROW(ColouredNoise{o}, std::invalid_argument);
  o = TwoChannels();
  o.std = Eigen::Vector3d(1, 1, 1);
  EXPECT_THROW(ColouredNoise{o}, std::invalid_argument);
  ColouredNoise a(TwoChannels());
  int pos = 0;
  EXPECT_THROW(a.ReadState(Eigen::Vector3d(-1, 0, 0), &pos), std::invalid_argument);
  pos = 0;
  EXPECT_THROW(a.ReadState(Eigen::Vector2d(1, 0), &pos), std::invalid_argument);
}

}  // namespace
}  // namespace softmpc
