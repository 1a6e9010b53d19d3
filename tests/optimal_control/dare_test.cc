// DARE: residual and closed-loop stability on random stabilisable systems; the gain against
// an independent value iteration and the scalar closed form.
#include "optimal_control/dare.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <iostream>
#include <random>

namespace softmpc {
namespace {

double SpectralRadius(const Eigen::MatrixXd& M) {
  return Eigen::EigenSolver<Eigen::MatrixXd>(M, false).eigenvalues().cwiseAbs().maxCoeff();
}

// Independent computation: Riccati recursion P ← Q + AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA from P = 0
// until it stops changing (written here, not shared with the solver).
Eigen::MatrixXd ValueIterationGain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                   const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R) {
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(A.rows(), A.rows());
  for (int it = 0; it < 200000; ++it) {
    const Eigen::MatrixXd S = R + B.transpose() * P * B;
    const Eigen::MatrixXd Pn = Q + A.transpose() * P * A -
                               A.transpose() * P * B * S.ldlt().solve(B.transpose() * P * A);
    const double d = (Pn - P).norm();
    P = 0.5 * (Pn + Pn.transpose());
    if (d < 1e-14 * P.norm()) break;
  }
  return -(R + B.transpose() * P * B).ldlt().solve(B.transpose() * P * A);
}

TEST(DareTest, RandomStabilisableSystemsSatisfyRiccatiAndStabilise) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> radius(0.5, 1.6);
  DareSolver solver;
  int unstable_open_loop = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 2 + trial % 9, m = 1 + trial % 3;
    Eigen::MatrixXd A(n, n), B(n, m);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) A(i, j) = normal(rng);
    A *= radius(rng) / SpectralRadius(A);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j) B(i, j) = normal(rng);
    if (trial % 4 == 3 && n >= 3) {
      // Stabilisable but not controllable: a stable mode (0.7) that B does not reach.
      A.row(n - 1).setZero();
      A.col(n - 1).setZero();
      A(n - 1, n - 1) = 0.7;
      B.row(n - 1).setZero();
    }
    Eigen::MatrixXd C(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) C(i, j) = normal(rng);
    const Eigen::MatrixXd Q = C.transpose() * C + 1e-3 * Eigen::MatrixXd::Identity(n, n);
    Eigen::MatrixXd Rh(m, m);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < m; ++j) Rh(i, j) = normal(rng);
    const Eigen::MatrixXd R = Rh.transpose() * Rh + 0.1 * Eigen::MatrixXd::Identity(m, m);
    if (SpectralRadius(A) > 1) ++unstable_open_loop;
    Eigen::MatrixXd P, K;
    const DareResult res = solver.Solve(A, B, Q, R, &P, &K);
    ASSERT_TRUE(res.ok()) << "trial " << trial << " status " << ToString(res.status);
    EXPECT_LT(DareRelativeResidual(A, B, Q, R, P), 1e-9) << "trial " << trial;
    EXPECT_LT(res.relative_residual, 1e-9);
    EXPECT_LT(SpectralRadius(A + B * K), 1.0) << "trial " << trial;
    EXPECT_LT((P - P.transpose()).norm(), 1e-9 * P.norm());
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P).eigenvalues().minCoeff(), 0);
  }
  EXPECT_GT(unstable_open_loop, 10);  // the sample really contains unstable plants
}

TEST(DareTest, GainMatchesValueIterationOnFixedCase) {
  // Discretised double integrator with a lightly damped oscillator (T = 0.1 s).
  Eigen::MatrixXd A(4, 4), B(4, 2);
  A << 1, 0.1, 0, 0,  //
      0, 1, 0, 0,     //
      0, 0, 0.98, 0.1,  //
      0, 0, -0.4, 0.97;
  B << 0.005, 0, 0.1, 0.02, 0, 0.005, 0.01, 0.1;
  const Eigen::MatrixXd Q = Eigen::Vector4d(10, 1, 5, 0.5).asDiagonal();
  const Eigen::MatrixXd R = Eigen::Vector2d(0.1, 0.2).asDiagonal();
  Eigen::MatrixXd P, K;
  DareSolver solver;
  ASSERT_TRUE(solver.Solve(A, B, Q, R, &P, &K).ok());
  const Eigen::MatrixXd K_vi = ValueIterationGain(A, B, Q, R);
  EXPECT_LT((K - K_vi).norm(), 1e-8 * K_vi.norm()) << K << "\n" << K_vi;
}

TEST(DareTest, ScalarClosedForm) {
  // p = a²p − a²b²p²/(r + b²p) + q  ⇔  b²p² + (r − a²r − qb²)p − qr = 0.
  const double a = 1.3, b = 0.4, q = 2.0, r = 0.5;
  const double bb = b * b, lin = r - a * a * r - q * bb;
  const double p = (-lin + std::sqrt(lin * lin + 4 * bb * q * r)) / (2 * bb);
  Eigen::MatrixXd P, K;
  DareSolver solver;
  ASSERT_TRUE(solver.Solve(Eigen::MatrixXd::Constant(1, 1, a), Eigen::MatrixXd::Constant(1, 1, b),
                           Eigen::MatrixXd::Constant(1, 1, q), Eigen::MatrixXd::Constant(1, 1, r),
                           &P, &K)
                  .ok());
  EXPECT_NEAR(P(0, 0), p, 1e-12 * p);
  EXPECT_NEAR(K(0, 0), -a * b * p / (r + bb * p), 1e-12);
}

TEST(DareTest, RejectsInvalidInput) {
  Eigen::MatrixXd P, K;
  DareSolver solver;
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(2, 2);
  A(0, 1) = std::nan("");
  EXPECT_EQ(solver.Solve(A, Eigen::MatrixXd::Ones(2, 1), Eigen::MatrixXd::Identity(2, 2),
                         Eigen::MatrixXd::Identity(1, 1), &P, &K)
                .status,
            DareStatus::kInvalidInput);
  EXPECT_EQ(solver.Solve(Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Ones(3, 1),
                         Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Identity(1, 1), &P, &K)
                .status,
            DareStatus::kInvalidInput);
}

}  // namespace
}  // namespace softmpc

#include "model/arm_model.h"
#include "model/dynamics.h"
#include "model/linear_model.h"

namespace softmpc {
namespace {

// The tube gain's actual use: (A_d, B_d) of SoPrA at 15 Hz across the workspace, with the tube
// weights of config/controllers/robust_mpc.yaml (Pa-scale inputs: badly scaled on purpose).
TEST(DareTest, ArmModelAcrossTheWorkspace) {
  const ArmModel model = ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  ArmData data = model.MakeData();
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> q_dist(-0.8, 0.8), dq_dist(-1, 1);
  DareSolver solver;
  double worst = 0;
  for (bool pressure_states : {false, true}) {
    LinearModelOptions lo;
    lo.pressure_states = pressure_states;
    LinearModelWorkspace ws(model, lo);
    LinearModel lm;
    ws.Allocate(&lm);
    const int nx = lm.nx();
    Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(nx, nx);
    for (int i = 0; i < nx; ++i) Q(i, i) = i < 4 ? 1.0 : (i < 8 ? 1e-2 : 1e-10);
    const Eigen::MatrixXd R = Eigen::MatrixXd::Identity(4, 4) * 1e-10;
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::VectorXd q(4), dq(4);
      for (int i = 0; i < 4; ++i) q[i] = q_dist(rng), dq[i] = dq_dist(rng);
      UpdateModel(model, data, q, dq);
      Discretize(model, data, 1.0 / 15, ws, &lm);
      Eigen::MatrixXd P, K;
      const DareResult res = solver.Solve(lm.Ad, lm.Bd, Q, R, &P, &K);
      ASSERT_TRUE(res.ok());
      const double rel = DareRelativeResidual(lm.Ad, lm.Bd, Q, R, P);
      worst = std::max(worst, rel);
      EXPECT_LT(rel, 1e-9);
      EXPECT_LT(SpectralRadius(lm.Ad + lm.Bd * K), 1.0);
    }
  }
  std::cout << "[metrics] worst DARE relative residual on the arm: " << worst << "\n";
}

}  // namespace
}  // namespace softmpc
