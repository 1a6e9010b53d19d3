// Identification round trips on data from the plants: CvodePlant (the model class is right, the
// parameters are not: recover them) and BulletPlant (the model class is wrong: predict better).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "identification/arm_fit.h"
#include "identification/excitation.h"
#include "identification/pressure_fit.h"
#include "identification/simulation.h"
#include "plants/bullet_plant.h"
#include "plants/cvode_plant.h"
#include "plants/estimator.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;

ArmParams Nominal() { return LoadArmParams(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

// Truth: every k, d, a off the defaults by 20-30 %, valves per chamber off-grid.
ArmParams Truth() {
  ArmParams p = Nominal();
  const double k[2] = {1.3, 0.75}, d[2] = {0.7, 1.3}, a[2] = {1.25, 0.8};
  for (int s = 0; s < 2; ++s) {
    p.segments[s].stiffness_nm_per_rad *= k[s];
    p.segments[s].damping_nms_per_rad *= d[s];
    p.segments[s].actuation_gain_nm_per_pa *= a[s];
  }
  const double tau[6] = {0.047, 0.0733, 0.061, 0.052, 0.0815, 0.0668};
  const double dead[6] = {0.0287, 0.0451, 0.0362, 0.0523, 0.0318, 0.0405};
  for (int c = 0; c < 6; ++c) p.valves[c] = {tau[c], dead[c]};
  return p;
}

SensorOptions Noisy(unsigned seed) {
  SensorOptions s;
  s.rotation_noise_rad = 1e-3;
  s.position_noise_m = 2e-4;
  s.pressure_noise_pa = 200.0;
  s.seed = seed;
  return s;
}

// Runs an excitation schedule open loop: row k is the measurement at t_k and the command issued
// at t_k (held over [t_k, t_k+1)); q from the motion-capture frames through the estimator.
TimeSeriesLog Excite(Plant& plant, const ArmModel& arm, const ExcitationSchedule& sched) {
  StateEstimator estimator(arm);
  const int n = static_cast<int>(sched.time.size()), nq = arm.nq(), nc = arm.num_chambers();
  TimeSeriesLog log;
  log.source = plant.name() + " excitation";
  log.format = LogFormat::kSoftmpcRun;
  log.time = sched.time;
  log.p_cmd = sched.pressures;
  log.q.resize(n, nq);
  log.p_meas.resize(n, nc);
  log.piece_starts = {0};
  for (int k = 0; k < n; ++k) {
    if (k > 0) {
      EXPECT_EQ(plant.Step(sched.time[k] - sched.time[k - 1], sched.pressures.row(k - 1).transpose()),
                StepStatus::kOk);
    }
    const Measurement& m = plant.Measure();
    estimator.Update(m);
    log.q.row(k) = estimator.q().transpose();
    log.p_meas.row(k) = m.chamber_pressures.transpose();
  }
  return log;
}

ExcitationSchedule Schedule(unsigned seed, double duration_s) {
  ExcitationOptions eo;
  eo.duration_s = duration_s;
  eo.sample_time_s = 0.01;
  eo.seed = seed;
  return MakeExcitation(6, eo);
}

TEST(PlantRoundTripTest, CvodePlantRecoversArmAndValveParametersWithinFivePercent) {
  const ArmParams truth = Truth();
  const fs::path truth_file = fs::temp_directory_path() / "softmpc_ident_truth_arm.yaml";
  SaveArmParams(truth, truth_file);
  const ArmModel nominal = ArmModel::FromParams(Nominal());
  CvodePlantOptions po;
  po.mismatch.arm_file = truth_file.string();
  po.sensor = Noisy(5);
  const auto t0 = std::chrono::steady_clock::now();
  TimeSeriesLog log;
  {
    CvodePlant plant(nominal, po);
    log = Excite(plant, nominal, Schedule(21, 20.0));
  }
  std::cout << "CvodePlant run of 20 s: "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s\n";

  // Valves: τ and dead time per chamber within 5 %, std devs consistent with the errors.
  PressureFitResult valves = FitPressureDynamics({log});
  std::cout << valves.Report();
  for (int c = 0; c < 6; ++c) {
    const auto& f = valves.chambers[c];
    ASSERT_TRUE(f.excited);
    EXPECT_NEAR(f.tau_s, truth.valves[c].tau_s, 0.05 * truth.valves[c].tau_s) << c;
    EXPECT_NEAR(f.dead_time_s, truth.valves[c].dead_time_s, 0.05 * truth.valves[c].dead_time_s)
        << c;
    EXPECT_LT(std::abs(f.tau_s - truth.valves[c].tau_s), 4 * f.tau_std_s + 1e-4) << c;
    EXPECT_LT(std::abs(f.dead_time_s - truth.valves[c].dead_time_s), 4 * f.dead_time_std_s + 1e-4)
        << c;
  }

  // Arm: k, d, a within 5 %, std devs consistent with the errors.
  ArmFitResult fit = FitArmDynamics(Nominal(), {log});
  std::cout << fit.Report();
  ASSERT_TRUE(fit.converged);
  ASSERT_TRUE(fit.covariance_ok);
  double z2 = 0;
  for (int s = 0; s < 2; ++s) {
    const auto& e = fit.segments[s];
    const auto& t = truth.segments[s];
    const double err[3] = {e.stiffness - t.stiffness_nm_per_rad, e.damping - t.damping_nms_per_rad,
                           e.gain - t.actuation_gain_nm_per_pa};
    const double sd[3] = {e.stiffness_std, e.damping_std, e.gain_std};
    const double tv[3] = {t.stiffness_nm_per_rad, t.damping_nms_per_rad, t.actuation_gain_nm_per_pa};
    for (int i = 0; i < 3; ++i) {
      std::cout << "segment " << s << " param " << i << " rel. error " << err[i] / tv[i]
                << " z = " << err[i] / sd[i] << "\n";
      EXPECT_LT(std::abs(err[i]), 0.05 * tv[i]) << s << " " << i;
      EXPECT_LT(std::abs(err[i]), 4 * sd[i]) << s << " " << i;
      EXPECT_LT(sd[i], 0.05 * tv[i]) << s << " " << i;
      z2 += err[i] * err[i] / (sd[i] * sd[i]);
    }
  }
  // Calibrated, not just conservative: the RMS z-score of the six estimates is of order one
  // (for honest std devs it is χ₆/√6, 95 % within [0.5, 1.6]).
  std::cout << "RMS z-score " << std::sqrt(z2 / 6) << "\n";
  EXPECT_GT(std::sqrt(z2 / 6), 0.3);
  EXPECT_LT(std::sqrt(z2 / 6), 2.5);
}

TEST(PlantRoundTripTest, BulletPlantIdentifiedPccPredictsHeldOutRunBetterThanNominal) {
  const ArmModel nominal = ArmModel::FromParams(Nominal());
  BulletPlantOptions bo;
  bo.sensor = Noisy(7);
  // A softer, weaker arm than the nominal model, as the real SoPrA appears to be.
  bo.mismatch.stiffness_scale = 0.8;
  bo.mismatch.actuation_scale = 1.15;
  bo.mismatch.damping_scale = 1.4;
  const auto t0 = std::chrono::steady_clock::now();
  TimeSeriesLog train, test;
  {
    BulletPlant plant(nominal, bo);
    train = Excite(plant, nominal, Schedule(31, 12.0));
  }
  {
    BulletPlant plant(nominal, bo);
    test = Excite(plant, nominal, Schedule(32, 8.0));
  }
  std::cout << "BulletPlant runs of 20 s: "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s\n";
  ArmFitResult fit = FitArmDynamics(Nominal(), {train});
  std::cout << fit.Report();
  ASSERT_TRUE(fit.converged);
  PredictionError en = MultiStepPredictionError(nominal, {test});
  PredictionError ei = MultiStepPredictionError(ArmModel::FromParams(fit.params), {test});
  std::cout << "BulletPlant held-out 0.5 s prediction RMSE: nominal " << en.rmse_rad
            << " rad, identified " << ei.rmse_rad << " rad, ratio " << ei.rmse_rad / en.rmse_rad
            << "\n";
  EXPECT_EQ(ei.diverged, 0);
  EXPECT_LT(ei.rmse_rad, 0.7 * en.rmse_rad);
}

}  // namespace
}  // namespace softmpc
