#include "identification/excitation.h"

#include <gtest/gtest.h>

#include <cmath>

namespace softmpc {
namespace {

ExcitationOptions Options(ExcitationKind kind) {
  ExcitationOptions o;
  o.kind = kind;
  o.duration_s = 10;
  o.sample_time_s = 0.01;
  o.p_low_pa = 2000;
  o.p_high_pa = 40000;
  o.max_rate_pa_per_s = 1e5;
  return o;
}

class ExcitationKindTest : public ::testing::TestWithParam<ExcitationKind> {};

TEST_P(ExcitationKindTest, StaysInsideLimitsStartsAndEndsAtRestAndExcites) {
  const ExcitationOptions o = Options(GetParam());
  ExcitationSchedule s = MakeExcitation(6, o);
  ASSERT_EQ(s.time.size(), 1001);
  ASSERT_EQ(s.pressures.cols(), 6);
  EXPECT_DOUBLE_EQ(s.time[1000], 10.0);
  std::string why;
  EXPECT_TRUE(CheckExcitation(s, o, &why)) << why;
  EXPECT_GE(s.pressures.minCoeff(), o.p_low_pa);
  EXPECT_LE(s.pressures.maxCoeff(), o.p_high_pa);
  for (int c = 0; c < 6; ++c) {
    EXPECT_DOUBLE_EQ(s.pressures(0, c), o.p_low_pa);
    EXPECT_NEAR(s.pressures(1000, c), o.p_low_pa, 1e-9);
    for (int k = 1; k <= 1000; ++k)
      EXPECT_LE(std::abs(s.pressures(k, c) - s.pressures(k - 1, c)),
                o.max_rate_pa_per_s * o.sample_time_s * (1 + 1e-12));
    // It uses most of the allowed range, and the chambers are not all the same signal.
    EXPECT_GT(s.pressures.col(c).maxCoeff() - s.pressures.col(c).minCoeff(),
              0.5 * (o.p_high_pa - o.p_low_pa));
  }
  EXPECT_GT((s.pressures.col(0) - s.pressures.col(1)).cwiseAbs().maxCoeff(), 5000);
}

INSTANTIATE_TEST_SUITE_P(AllKinds, ExcitationKindTest,
                         ::testing::Values(ExcitationKind::kSteps, ExcitationKind::kChirp,
                                           ExcitationKind::kMultisine));

TEST(ExcitationTest, DeterministicInSeedAndDifferentAcrossSeeds) {
  ExcitationOptions o = Options(ExcitationKind::kMultisine);
  ExcitationSchedule a = MakeExcitation(3, o), b = MakeExcitation(3, o);
  EXPECT_EQ(a.pressures, b.pressures);
  o.seed = 2;
  ExcitationSchedule c = MakeExcitation(3, o);
  EXPECT_GT((a.pressures - c.pressures).cwiseAbs().maxCoeff(), 1000);
}

TEST(ExcitationTest, RateLimiterIsActiveForFastSteps) {
  ExcitationOptions o = Options(ExcitationKind::kSteps);
  o.max_rate_pa_per_s = 2e4;  // 200 Pa per sample: steps become ramps
  ExcitationSchedule s = MakeExcitation(3, o);
  std::string why;
  EXPECT_TRUE(CheckExcitation(s, o, &why)) << why;
  double max_step = 0;
  for (int k = 1; k < s.time.size(); ++k)
    max_step = std::max(max_step, (s.pressures.row(k) - s.pressures.row(k - 1)).cwiseAbs().maxCoeff());
  EXPECT_NEAR(max_step, 200.0, 1e-6);
}

TEST(ExcitationTest, CheckerRejectsViolations) {
  const ExcitationOptions o = Options(ExcitationKind::kChirp);
  ExcitationSchedule s = MakeExcitation(3, o);
  std::string why;
  ExcitationSchedule high = s;
  high.pressures(500, 1) = o.p_high_pa + 1;
  EXPECT_FALSE(CheckExcitation(high, o, &why));
  EXPECT_NE(why.find("sample 500 chamber 1"), std::string::npos) << why;
  ExcitationSchedule jump = s;
  const double mid = 0.5 * (o.p_low_pa + o.p_high_pa);
  jump.pressures(300, 2) = jump.pressures(300, 2) > mid ? o.p_low_pa : o.p_high_pa;  // in range
  EXPECT_FALSE(CheckExcitation(jump, o, &why));
  EXPECT_NE(why.find("rate"), std::string::npos) << why;
  ExcitationSchedule nan = s;
  nan.pressures(10, 0) = std::nan("");
  EXPECT_FALSE(CheckExcitation(nan, o, &why));
}

TEST(ExcitationTest, InvalidOptionsAreRejected) {
  ExcitationOptions o;
  o.p_high_pa = o.p_low_pa;
  EXPECT_THROW(MakeExcitation(6, o), std::invalid_argument);
  o = ExcitationOptions{};
  o.f_max_hz = 80;  // above Nyquist at 100 Hz
  EXPECT_THROW(MakeExcitation(6, o), std::invalid_argument);
  EXPECT_THROW(MakeExcitation(4, ExcitationOptions{}), std::invalid_argument);
  EXPECT_THROW(ParseExcitationKind("noise"), std::invalid_argument);
}

}  // namespace
}  // namespace softmpc
