// Simulated logs of a known arm, for the tests of the identification's fits.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <random>

#include "identification/excitation.h"
#include "identification/log.h"
#include "identification/pressure_fit.h"
#include "identification/simulation.h"
#include "model/arm_data.h"
#include "model/arm_model.h"

namespace softmpc::testing {

/// Open-loop run of the full nonlinear model (RK4 at 1 ms) driven by the excitation generator's
/// schedule through the valves, sampled at 100 Hz with Gaussian noise on q and on the measured
/// pressures.
inline TimeSeriesLog SimulatedRun(const ArmParams& truth, unsigned seed, double duration_s,
                                  double q_noise, double p_noise) {
  ExcitationOptions eo;
  eo.duration_s = duration_s;
  eo.sample_time_s = 0.01;
  eo.seed = seed;
  ExcitationSchedule sched = MakeExcitation(6, eo);
  TimeSeriesLog log;
  log.source = "simulated";
  log.time = sched.time;
  log.p_cmd = sched.pressures;
  const int n = log.size();
  Eigen::MatrixXd p(n, 6);
  for (int c = 0; c < 6; ++c)
    p.col(c) = SimulateValve(log.time, log.p_cmd.col(c), 0.0, truth.valves[c].tau_s,
                             truth.valves[c].dead_time_s);
  ArmModel model = ArmModel::FromParams(truth);
  ArmData data = model.MakeData();
  Eigen::MatrixXd q, dq;
  SimulationOptions so;
  so.max_step_s = 0.001;
  EXPECT_TRUE(SimulateArm(model, data, log.time, p, 0, n, Eigen::VectorXd::Zero(4),
                          Eigen::VectorXd::Zero(4), so, &q, &dq));
  std::mt19937 rng(seed + 100);
  std::normal_distribution<double> nq(0, q_noise), np(0, p_noise);
  log.q = q.unaryExpr([&](double v) { return v + nq(rng); });
  log.p_meas = p.unaryExpr([&](double v) { return v + np(rng); });
  log.piece_starts = {0};
  return log;
}

}  // namespace softmpc::testing
