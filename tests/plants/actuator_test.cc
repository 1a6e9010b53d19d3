// Actuator: lag + dead time against the analytic curve, and command sanitising.
#include "plants/actuator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace softmpc {
namespace {

ActuatorOptions ThreeChambers(double tau, double dead) {
  ActuatorOptions o;
  o.tau_s = {tau, tau, tau};
  o.dead_time_s = {dead, dead, dead};
  o.p_max_pa = 65000;
  return o;
}

// Step of height P at t = 0: p(t) = 0 for t < T_d, P (1 − exp(−(t − T_d)/τ)) after.
double StepResponse(double t, double P, double tau, double dead) {
  return t < dead ? 0.0 : P * (1 - std::exp(-(t - dead) / tau));
}

TEST(Actuator, StepMatchesAnalyticLagPlusDeadTimeWithDeadTimeOffGrid) {
  const double tau = 0.06, dead = 0.037, dt = 0.01;  // dead time not a multiple of dt
  Actuator act(ThreeChambers(tau, dead));
  act.Reset(0, Eigen::Vector3d::Zero());
  const Eigen::Vector3d cmd(20000, 0, 65000);
  double t = 0;
  double worst = 0;
  for (int k = 0; k < 50; ++k) {
    act.Command(t, cmd);  // the same command every step: one event only
    act.Advance(t, t + dt);
    t += dt;
    worst = std::max(worst, std::abs(act.pressure()[0] - StepResponse(t, 20000, tau, dead)));
    worst = std::max(worst, std::abs(act.pressure()[2] - StepResponse(t, 65000, tau, dead)));
    EXPECT_EQ(act.pressure()[1], 0.0);
  }
  EXPECT_LT(worst, 1e-9);
  // Before the dead time has passed nothing moved; just after, it did.
  Actuator a2(ThreeChambers(tau, dead));
  a2.Reset(0, Eigen::Vector3d::Zero());
  a2.Command(0, cmd);
  a2.Advance(0, 0.036);
  EXPECT_EQ(a2.pressure()[0], 0.0);
  a2.Advance(0.036, 0.040);
  EXPECT_NEAR(a2.pressure()[0], StepResponse(0.040, 20000, tau, dead), 1e-9);
  EXPECT_GT(a2.pressure()[0], 0.0);
}

TEST(Actuator, SubstepsDoNotChangeTheExactSolution) {
  Actuator coarse(ThreeChambers(0.05, 0.013)), fine(ThreeChambers(0.05, 0.013));
  coarse.Reset(0, Eigen::Vector3d(1000, 2000, 3000));
  fine.Reset(0, Eigen::Vector3d(1000, 2000, 3000));
  const Eigen::Vector3d c1(5000, 0, 40000), c2(0, 60000, 10000);
  coarse.Command(0, c1);
  fine.Command(0, c1);
  coarse.Command(0.02, c2);  // queued before advancing: takes effect at 0.033
  coarse.Advance(0, 0.1);
  for (int i = 0; i < 100; ++i) {
    if (i == 20) fine.Command(0.02, c2);
    fine.Advance(i * 1e-3, (i + 1) * 1e-3);
  }
  EXPECT_LT((coarse.pressure() - fine.pressure()).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(Actuator, ClampsOutOfRangeAndRejectsNonFinite) {
  Actuator act(ThreeChambers(0.06, 0.04));
  Eigen::Vector3d out(1, 2, 3);
  bool clamped = false;
  EXPECT_TRUE(act.Sanitize(Eigen::Vector3d(-5, 1e6, 100), out, &clamped));
  EXPECT_TRUE(clamped);
  EXPECT_EQ(out, Eigen::Vector3d(0, 65000, 100));
  EXPECT_TRUE(act.Sanitize(Eigen::Vector3d(0, 65000, 100), out, &clamped));
  EXPECT_FALSE(clamped);
  out = Eigen::Vector3d(1, 2, 3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(act.Sanitize(Eigen::Vector3d(nan, 0, 0), out));
  EXPECT_FALSE(act.Sanitize(Eigen::Vector3d(0, inf, 0), out));
  EXPECT_FALSE(act.Sanitize(Eigen::Vector3d(0, 0, -inf), out));
  EXPECT_FALSE(act.Sanitize(Eigen::Vector2d(0, 0), out));
  EXPECT_EQ(out, Eigen::Vector3d(1, 2, 3));  // untouched
}

TEST(Actuator, StateRoundTripContinuesIdentically) {
  Actuator a(ThreeChambers(0.06, 0.04));
  a.Reset(0, Eigen::Vector3d::Zero());
  a.Command(0, Eigen::Vector3d(1000, 2000, 3000));
  a.Advance(0, 0.01);
  a.Command(0.01, Eigen::Vector3d(4000, 0, 3000));
  a.Advance(0.01, 0.02);
  std::vector<double> s;
  a.AppendState(&s);
  Actuator b(ThreeChambers(0.06, 0.04));
  int pos = 0;
  b.ReadState(Eigen::Map<Eigen::VectorXd>(s.data(), s.size()), &pos);
  EXPECT_EQ(pos, static_cast<int>(s.size()));
  a.Advance(0.02, 0.2);
  b.Advance(0.02, 0.2);
  EXPECT_EQ(a.pressure(), b.pressure());
}

TEST(Actuator, OptionsFromArmAndValidation) {
  ArmParams arm;
  arm.p_max_pa = 65000;
  arm.valves = {{0.06, 0.04}, {0.07, 0.05}, {0.08, 0.03}};
  ActuatorOptions o = ActuatorOptions::FromArm(arm);
  EXPECT_EQ(o.tau_s[1], 0.07);
  EXPECT_EQ(o.dead_time_s[2], 0.03);
  ValveOptions over;
  over.tau_s = 0.1;
  o = ActuatorOptions::FromArm(arm, over);
  EXPECT_EQ(o.tau_s[2], 0.1);
  EXPECT_EQ(o.dead_time_s[1], 0.05);
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.tau_s[0] = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("tau"), std::string::npos);
  EXPECT_THROW(Actuator{o}, std::invalid_argument);
}

}  // namespace
}  // namespace softmpc
