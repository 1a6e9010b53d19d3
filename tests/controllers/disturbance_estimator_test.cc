// The offset-free building blocks on their own: the augmented Kalman filter against a system
// whose disturbance parameters are known, and the tube's lag check against a brute-force
// simulation of the sampled loop with valves.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>

#include "controllers/disturbance_estimator.h"
#include "controllers/tube_stability.h"

namespace softmpc {
namespace {

DisturbanceOptions Options(const std::string& model, int nq, int nu) {
  DisturbanceOptions o;
  o.model = model;
  o.process_force_nm = Eigen::VectorXd::Constant(nq, 1e-4);
  o.process_gain = Eigen::VectorXd::Constant(nu, 3e-3);
  return o;
}

// x⁺ = A x + E d + B diag(u) γ + b u with a known θ = [d; γ] and a persistently exciting u: the
// filter's θ̂ converges to θ (measurement noise-free, process noise small).
TEST(DisturbanceEstimator, RecoversKnownForceAndGainOfALinearSystem) {
  const int nq = 2, nu = 2, nx = 4;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uni(-1, 1);
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(nx, nx);
  const double T = 0.05;
  A.topRightCorner(nq, nq) = T * Eigen::MatrixXd::Identity(nq, nq);
  A.bottomLeftCorner(nq, nq) = -T * 4 * Eigen::MatrixXd::Identity(nq, nq);
  A.bottomRightCorner(nq, nq) *= 0.9;
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(nx, nq);
  E.bottomRows(nq) = T * Eigen::MatrixXd::Identity(nq, nq);
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(nx, nu);
  B.bottomRows(nu) << 0.3 * T, 0.1 * T, -0.05 * T, 0.25 * T;
  const Eigen::Vector2d d(0.03, -0.02), gamma(-0.2, 0.15);
  DisturbanceEstimator f(nx, nq, nu, Options("force_and_gain", nq, nu));
  Eigen::VectorXd x = Eigen::VectorXd::Zero(nx), u(nu);
  Eigen::MatrixXd G(nx, nq + nu);
  for (int k = 0; k < 3000; ++k) {
    f.Update(x);
    for (int i = 0; i < nu; ++i) u[i] = 1.0 + 0.8 * std::sin(0.05 * k * (i + 1) + i);
    G << E, B * u.asDiagonal();
    const Eigen::VectorXd input = B * u;
    f.Predict(A, G, input);
    x = A * x + input + E * d + B * u.asDiagonal() * gamma;
  }
  EXPECT_LT((f.force() - d).norm(), 1e-3 * d.norm()) << f.force().transpose();
  EXPECT_LT((f.gain() - gamma).norm(), 1e-3 * gamma.norm()) << f.gain().transpose();
  // Without the gain model the same data gives a force that cannot explain the gain error: the
  // innovations stay large where the full model's vanish.
  DisturbanceEstimator force_only(nx, nq, nu, Options("generalized_force", nq, nu));
  x.setZero();
  double inn_full = 0, inn_force = 0;
  DisturbanceEstimator full(nx, nq, nu, Options("force_and_gain", nq, nu));
  Eigen::MatrixXd Gf(nx, nq);
  for (int k = 0; k < 3000; ++k) {
    full.Update(x);
    force_only.Update(x);
    if (k > 2000) {
      inn_full = std::max(inn_full, full.innovation().norm());
      inn_force = std::max(inn_force, force_only.innovation().norm());
    }
    for (int i = 0; i < nu; ++i) u[i] = 1.0 + 0.8 * std::sin(0.05 * k * (i + 1) + i);
    G << E, B * u.asDiagonal();
    Gf = E;
    const Eigen::VectorXd input = B * u;
    full.Predict(A, G, input);
    force_only.Predict(A, Gf, input);
    x = A * x + input + E * d + B * u.asDiagonal() * gamma;
  }
  EXPECT_LT(inn_full, 1e-5);
  EXPECT_GT(inn_force, 30 * inn_full) << inn_force << " vs " << inn_full;
}

TEST(DisturbanceEstimator, BoundsTheEstimateAndSkipsNonFiniteData) {
  const int nq = 1, nu = 1, nx = 2;
  DisturbanceOptions o = Options("generalized_force", nq, nu);
  o.max_force_nm = 0.01;
  DisturbanceEstimator f(nx, nq, nu, o);
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(2, 2), G(2, 1);
  G << 0, 1;
  Eigen::Vector2d x(0, 0);
  for (int k = 0; k < 200; ++k) {
    f.Update(x);
    f.Predict(A, G, Eigen::Vector2d::Zero());
    x = A * x + G * 1.0;  // a force of 1 N·m, 100 times the bound
  }
  EXPECT_NEAR(f.force()[0], 0.01, 1e-15);
  const double before = f.force()[0];
  f.Update(Eigen::Vector2d(NAN, 0));                     // refused: no change
  f.Predict(A * NAN, G, Eigen::Vector2d::Zero());        // refused: no prediction
  f.Update(x);                                           // restarts x̂ at the measurement
  EXPECT_EQ(f.force()[0], before);
  EXPECT_EQ(f.innovation().norm(), 0);
  EXPECT_EQ(f.state(), Eigen::VectorXd(x));
}

// The spectral radius of the check's closed-loop matrix against a brute-force simulation of the
// same sampled loop: a lightly damped oscillator ẍ = −ω² x − 2ζω ẋ + b p_a, valves τ ṗ_a = u(t − δ)
// − p_a integrated by fine RK4 steps with the command held over each period and delayed by δ.
// After a long run ‖state‖^(1/k) approaches the spectral radius.
double SimulatedGrowth(const Eigen::MatrixXd& Ac, const Eigen::MatrixXd& Bc, const Eigen::MatrixXd& K,
                       double T, double tau, double delay, int periods) {
  const int sub = 400;
  const double h = T / sub;
  Eigen::Vector2d x(0.01, 0);
  double p = 0;
  std::vector<double> commands;  // u_k, k = 0, 1, …
  double norm0 = 0, normk = 0;
  for (int k = 0; k < periods; ++k) {
    commands.push_back((K * x)(0, 0));
    for (int s = 0; s < sub; ++s) {
      const double t = k * T + s * h;
      auto input = [&](double tt) {
        const double td = tt - delay;
        if (td < 0) return 0.0;
        const int j = std::min<int>(static_cast<int>(std::floor(td / T + 1e-12)), k);
        return commands[j];
      };
      auto f = [&](const Eigen::Vector2d& xx, double pp, double tt, Eigen::Vector2d* dx, double* dp) {
        *dx = Ac * xx + Bc * pp;
        *dp = (input(tt) - pp) / tau;
      };
      Eigen::Vector2d k1, k2, k3, k4;
      double l1, l2, l3, l4;
      f(x, p, t, &k1, &l1);
      f(x + h / 2 * k1, p + h / 2 * l1, t + h / 2, &k2, &l2);
      f(x + h / 2 * k2, p + h / 2 * l2, t + h / 2, &k3, &l3);
      f(x + h * k3, p + h * l3, t + h, &k4, &l4);
      x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      p += h / 6 * (l1 + 2 * l2 + 2 * l3 + l4);
    }
    const double n = std::hypot(x.norm(), p * 1e-3);
    if (k == periods / 2) norm0 = n;
    if (!std::isfinite(n) || n > 1e200) return NAN;
    normk = n;
  }
  return std::pow(normk / norm0, 1.0 / (periods - 1 - periods / 2));
}

TEST(TubeLagCheck, SpectralRadiusMatchesASimulationOfTheSampledLoopWithValves) {
  const double w = 12, zeta = 0.05, b = 2.0, T = 1.0 / 15;
  Eigen::MatrixXd Ac(2, 2), Bc(2, 1), K(1, 2);
  Ac << 0, 1, -w * w, -2 * zeta * w;
  Bc << 0, b;
  K << -40, -6;  // a damping feedback that the valves' phase lag turns unstable
  TubeLagCheckOptions o;
  o.scales = {1.0};
  for (double delay : {0.04, 0.1}) {  // below and above one period
    TubeLagCheck check(2, 1, T, 0.06, delay, o);
    check.Prepare(Ac, Bc);
    for (double alpha : {0.2, 1.0}) {
      const double rho = check.SpectralRadius(K, alpha);
      const double sim = SimulatedGrowth(Ac, Bc, alpha * K, T, 0.06, delay, 1500);
      EXPECT_NEAR(rho, sim, 0.01 * rho) << "delay " << delay << " alpha " << alpha;
    }
  }
  // Scale: the largest α within the limit, to the bisection's resolution.
  TubeLagCheck check(2, 1, T, 0.06, 0.1, o);
  const double alpha = check.Scale(Ac, Bc, K);
  check.Prepare(Ac, Bc);
  EXPECT_GT(alpha, 0.0);
  EXPECT_LT(alpha, 1.0);
  EXPECT_LE(check.SpectralRadius(K, alpha), o.max_spectral_radius);
  EXPECT_GT(check.SpectralRadius(K, alpha + std::ldexp(1.0, -o.bisection_steps)),
            o.max_spectral_radius);
}

// Within (the norm-of-powers certificate, eigenvalues where it does not pass) gives the
// eigenvalues' verdict, ρ ≤ limit, on every gain of a sweep across the stability boundary of the
// test loop above and with a limit moved through its spectral radius; the certificate decides
// the clearly stable cases (it is used) and none of the unstable ones (it is sound).
TEST(TubeLagCheck, WithinIsTheEigenvaluesVerdictAndTheCertificateDecidesTheClearCases) {
  const double w = 12, zeta = 0.05, b = 2.0, T = 1.0 / 15;
  Eigen::MatrixXd Ac(2, 2), Bc(2, 1), K(1, 2);
  Ac << 0, 1, -w * w, -2 * zeta * w;
  Bc << 0, b;
  K << -40, -6;
  TubeLagCheckOptions o;
  o.scales = {0.5, 1.0, 2.0};
  TubeLagCheck check(2, 1, T, 0.06, 0.1, o);
  check.Prepare(Ac, Bc);
  int stable = 0, unstable = 0, clear = 0;
  for (int i = 0; i <= 200; ++i) {
    const double alpha = i / 100.0;  // 0 … 2: from the open loop to well past the boundary
    const double rho = check.SpectralRadius(K, alpha);
    for (double limit : {0.97, rho * (1 - 1e-6), rho * (1 + 1e-6), 0.5, 1.0}) {
      const long certified = check.certified();
      const bool within = check.Within(K, alpha, limit);
      EXPECT_EQ(within, rho <= limit) << "alpha " << alpha << " limit " << limit << " rho " << rho;
      (within ? stable : unstable)++;
      // Sound: a loop beyond the limit is never passed, by the certificate or otherwise (above);
      // and where the worst case is 1 % inside, the certificate alone decides all three.
      if (rho < 0.99 * limit) {
        EXPECT_EQ(check.certified() - certified, 3) << "alpha " << alpha;
        ++clear;
      }
    }
  }
  EXPECT_GT(stable, 100);
  EXPECT_GT(unstable, 100);
  EXPECT_GT(check.certified(), 100);    // the certificate decides most stable cases
  EXPECT_GT(check.by_eigenvalues(), 100);  // and leaves the marginal and unstable ones
  EXPECT_GE(clear, 5);
}

}  // namespace
}  // namespace softmpc
