// Sensor: seeded noise, sample rate, state round trip.
#include "plants/sensor.h"

#include <gtest/gtest.h>

#include <cmath>

namespace softmpc {
namespace {

Sensor MakeSensor(const SensorOptions& o) {
  Sensor s(o, 3, 6, 4);
  for (int i = 0; i < 3; ++i) s.truth().frames[i].translation() = Eigen::Vector3d(0, 0, -0.1 * i);
  s.truth().chamber_pressures.setConstant(10000);
  return s;
}

TEST(Sensor, SameSeedSameNoiseDifferentSeedDifferentNoise) {
  SensorOptions o;
  o.position_noise_m = 1e-3;
  o.rotation_noise_rad = 1e-2;
  o.pressure_noise_pa = 100;
  o.seed = 42;
  Sensor a = MakeSensor(o), b = MakeSensor(o);
  o.seed = 43;
  Sensor c = MakeSensor(o);
  for (Sensor* s : {&a, &b, &c}) {
    s->truth().time_s = 0.01;
    s->Sample();
  }
  EXPECT_EQ(a.measurement().frames[2].matrix(), b.measurement().frames[2].matrix());
  EXPECT_EQ(a.measurement().chamber_pressures, b.measurement().chamber_pressures);
  EXPECT_NE(a.measurement().chamber_pressures, c.measurement().chamber_pressures);
  EXPECT_NE(a.measurement().frames[1].translation(), Eigen::Vector3d(0, 0, -0.1));
  // Rotations stay rotations.
  const Eigen::Matrix3d R = a.measurement().frames[1].linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(Sensor, NoiseHasTheConfiguredStandardDeviation) {
  SensorOptions o;
  o.pressure_noise_pa = 250;
  o.seed = 7;
  Sensor s = MakeSensor(o);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int k = 0; k < 2000; ++k) {
    s.truth().time_s = 0.01 * (k + 1);
    s.Sample();
    for (int j = 0; j < 6; ++j) {
      const double e = s.measurement().chamber_pressures[j] - 10000;
      sum += e;
      sum2 += e * e;
      ++n;
    }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0, 250 * 4 / std::sqrt(n));
  EXPECT_NEAR(sd, 250, 250 * 0.05);
}

// The frames' noise: each position component and each component of the rotation vector that
// takes the true frame to the measured one has the configured σ and mean zero (4 standard errors;
// the σ of a sample standard deviation over n draws is about σ/√(2n), here under 1 %).
TEST(Sensor, FrameNoiseHasTheConfiguredStandardDeviations) {
  SensorOptions o;
  o.position_noise_m = 5e-4;
  o.rotation_noise_rad = 2e-3;
  o.seed = 11;
  Sensor s = MakeSensor(o);
  const Eigen::Isometry3d truth = s.truth().frames[1];
  Eigen::Vector3d sum_p = Eigen::Vector3d::Zero(), sum2_p = sum_p, sum_r = sum_p, sum2_r = sum_p;
  const int n = 3000;
  for (int k = 0; k < n; ++k) {
    s.truth().time_s = 0.01 * (k + 1);
    s.Sample();
    const Eigen::Isometry3d& m = s.measurement().frames[1];
    const Eigen::Vector3d dp = m.translation() - truth.translation();
    const Eigen::AngleAxisd aa(truth.linear().transpose() * m.linear());
    const Eigen::Vector3d dr = aa.angle() * aa.axis();
    sum_p += dp;
    sum2_p += dp.cwiseProduct(dp);
    sum_r += dr;
    sum2_r += dr.cwiseProduct(dr);
  }
  for (int i = 0; i < 3; ++i) {
    const double mp = sum_p[i] / n, sp = std::sqrt(sum2_p[i] / n - mp * mp);
    const double mr = sum_r[i] / n, sr = std::sqrt(sum2_r[i] / n - mr * mr);
    EXPECT_NEAR(mp, 0, 4 * 5e-4 / std::sqrt(n)) << i;
    EXPECT_NEAR(sp, 5e-4, 4 * 5e-4 / std::sqrt(2.0 * n)) << i;
    EXPECT_NEAR(mr, 0, 4 * 2e-3 / std::sqrt(n)) << i;
    EXPECT_NEAR(sr, 2e-3, 4 * 2e-3 / std::sqrt(2.0 * n)) << i;
  }
}

TEST(Sensor, RateHoldsTheSampleBetweenTicks) {
  SensorOptions o;
  o.rate_hz = 100;
  Sensor s = MakeSensor(o);
  EXPECT_TRUE(s.Due(0.0));
  s.truth().time_s = 0.0;
  s.Sample();
  EXPECT_FALSE(s.Due(0.004));
  EXPECT_FALSE(s.Due(0.0099));
  EXPECT_TRUE(s.Due(0.01));
  s.truth().time_s = 0.013;
  s.Sample();
  EXPECT_FALSE(s.Due(0.019));
  EXPECT_TRUE(s.Due(0.02));
  SensorOptions every;
  Sensor e = MakeSensor(every);
  e.truth().time_s = 0.5;
  e.Sample();
  EXPECT_FALSE(e.Due(0.5));
  EXPECT_TRUE(e.Due(0.51));
}

}  // namespace
}  // namespace softmpc
