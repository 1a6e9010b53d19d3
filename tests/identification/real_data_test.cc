// Identification on the real SoPrA closed-loop logs (data/sopra/MPC_logger_*.csv): fit on some
// files, predict the others, and say how much better than nominal the identified model is.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>

#include "identification/arm_fit.h"
#include "identification/simulation.h"

namespace softmpc {
namespace {

const std::string kData = SOFTMPC_SOURCE_DIR "/data/sopra/";

std::vector<TimeSeriesLog> Read(const std::vector<std::string>& names) {
  std::vector<TimeSeriesLog> logs;
  for (const auto& n : names) logs.push_back(ReadLog(kData + n));
  return logs;
}

double Degrees(double rad) {
  double d = rad * 180 / std::numbers::pi;
  while (d < 0) d += 360;
  while (d >= 360) d -= 360;
  return d;
}

TEST(RealDataTest, FitOnSomeClosedLoopLogsPredictsTheOthersBetterThanNominal) {
  const ArmParams nominal = LoadArmParams(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  const auto train = Read({"MPC_logger_4.csv", "MPC_logger_5.csv", "MPC_logger_hor72.csv"});
  const auto test = Read({"MPC_logger_6.csv", "MPC_logger_fast2.csv", "MPC_logger_hor73.csv",
                          "MPC_logger_longtime2.csv"});
  ArmFitOptions o;
  o.fit_chamber_directions = true;
  o.window_s = 0.5;
  o.smoothing.half_window_s = 0.1;
  o.max_iterations = 40;
  ArmFitResult fit = FitArmDynamics(nominal, train, o);
  std::cout << fit.Report();
  PredictionOptions po;
  po.smoothing = o.smoothing;
  po.horizon_s = 0.5;
  const PredictionError en = MultiStepPredictionError(ArmModel::FromParams(nominal), test, po);
  const PredictionError ei = MultiStepPredictionError(ArmModel::FromParams(fit.params), test, po);
  std::cout << "real closed-loop logs, held-out 0.5 s prediction RMSE: nominal " << en.rmse_rad
            << " rad, identified " << ei.rmse_rad << " rad, ratio " << ei.rmse_rad / en.rmse_rad
            << " (" << ei.windows << " windows)\n";
  // The identified parameters are a valid arm (ArmModel::FromParams validated them) with
  // finite, positive, uncertain-but-bounded estimates.
  for (const auto& e : fit.segments) {
    EXPECT_TRUE(std::isfinite(e.stiffness) && e.stiffness > 0);
    EXPECT_TRUE(std::isfinite(e.damping) && e.damping > 0);
    EXPECT_TRUE(std::isfinite(e.gain) && e.gain > 0);
    EXPECT_LT(e.stiffness_std, e.stiffness);
    EXPECT_LT(e.gain_std, e.gain);
  }
  // A fairer baseline: the nominal arm with the lab's chamber numbering (chambers 1 and 2
  // swapped, see below). The identified model must beat it too.
  ArmParams mirrored = nominal;
  for (auto& sp : mirrored.segments) sp.chamber_directions.row(1) *= -1;
  const PredictionError em = MultiStepPredictionError(ArmModel::FromParams(mirrored), test, po);
  std::cout << "  nominal with mirrored chamber numbering " << em.rmse_rad << " rad, ratio "
            << ei.rmse_rad / em.rmse_rad << "\n";
  EXPECT_LT(ei.rmse_rad, 0.8 * em.rmse_rad);
  EXPECT_EQ(ei.diverged, 0);
  EXPECT_GT(ei.windows, 50);
  EXPECT_LT(ei.rmse_rad, 0.5 * en.rmse_rad);
  // What the data says about the lab's chamber numbering: with their θy negated (README), their
  // chambers 1 and 2 bend towards ≈240° and ≈120°, the mirror image of our 120°/240° default.
  for (int s = 0; s < 2; ++s) {
    const auto& a = fit.segments[s].angles_rad;
    std::cout << "segment " << s << " chamber angles (deg): " << Degrees(a[0]) << ", "
              << Degrees(a[1]) << ", " << Degrees(a[2]) << "\n";
    EXPECT_NEAR(std::remainder(Degrees(a[0]), 360.0), 0.0, 25.0);
    EXPECT_NEAR(Degrees(a[1]), 240.0, 25.0);
    EXPECT_NEAR(Degrees(a[2]), 120.0, 25.0);
  }
}

}  // namespace
}  // namespace softmpc
