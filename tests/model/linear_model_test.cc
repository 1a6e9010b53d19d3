#include "model/linear_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>

#include "model/dynamics.h"
#include "model/statics.h"
#include "tests/model/test_arms.h"

namespace softmpc {
namespace {

using testing::MakeArm;
using testing::RandomVector;

// x(T_s) of ẋ = A x + B u + w from x0 with constant u, by RK4 with many small steps.
Eigen::VectorXd Rk4(const LinearModel& m, const Eigen::VectorXd& x0, const Eigen::VectorXd& u,
                    double T, int steps) {
  Eigen::VectorXd x = x0;
  const double h = T / steps;
  auto f = [&](const Eigen::VectorXd& s) -> Eigen::VectorXd { return m.Ac * s + m.Bc * u + m.wc; };
  for (int k = 0; k < steps; ++k) {
    const Eigen::VectorXd k1 = f(x), k2 = f(x + 0.5 * h * k1), k3 = f(x + 0.5 * h * k2),
                          k4 = f(x + h * k3);
    x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return x;
}

class ZohTest : public ::testing::TestWithParam<bool> {};

TEST_P(ZohTest, MatchesFineRk4AndClosedForm) {
  ArmModel model = MakeArm(2, 1);
  ArmData data = model.MakeData();
  LinearModelOptions options;
  options.pressure_states = GetParam();
  options.pressure_tau_s = 0.06;
  LinearModelWorkspace ws(model, options);
  LinearModel lin;
  std::mt19937_64 rng(30);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd q = RandomVector(rng, 4, 1.0), dq = RandomVector(rng, 4, 1.0);
    UpdateModel(model, data, q, dq);
    const double ts = 1.0 / 15.0;
    Discretize(model, data, ts, ws, &lin);
    const int nx = lin.nx();
    ASSERT_EQ(nx, options.pressure_states ? 12 : 8);
    const Eigen::VectorXd x0 = RandomVector(rng, nx, 0.5);
    Eigen::VectorXd u = RandomVector(rng, 4, 30e3);
    const Eigen::VectorXd exact = Rk4(lin, x0, u, ts, 4000);
    const Eigen::VectorXd zoh = lin.Ad * x0 + lin.Bd * u + lin.wd;
    EXPECT_LT((zoh - exact).norm(), 1e-9 * (1 + exact.norm()));
    // Closed form where A_c is invertible: B_d = A_c⁻¹(A_d − I)B_c, w_d = A_c⁻¹(A_d − I)w.
    const Eigen::MatrixXd Ac_inv = lin.Ac.inverse();
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(nx, nx);
    EXPECT_LT((lin.Bd - Ac_inv * (lin.Ad - I) * lin.Bc).norm(), 1e-9 * lin.Bd.norm());
    EXPECT_LT((lin.wd - Ac_inv * (lin.Ad - I) * lin.wc).norm(), 1e-9 * (lin.wd.norm() + 1e-12));
  }
}

INSTANTIATE_TEST_SUITE_P(PressureStates, ZohTest, ::testing::Values(false, true));

TEST(LinearModel, ContinuousMatricesFollowTheDesignFormulas) {
  ArmModel model = MakeArm(2, 1);
  ArmData data = model.MakeData();
  LinearModelWorkspace ws(model, {});
  LinearModel lin;
  Eigen::VectorXd q(4), dq(4);
  q << 0.3, -0.2, 0.5, 0.1;
  dq << 0.1, 0.2, -0.3, 0.4;
  UpdateModel(model, data, q, dq);
  Linearize(model, data, ws, &lin);
  const Eigen::MatrixXd Binv = data.B.inverse();
  EXPECT_LT((lin.Ac.block(4, 0, 4, 4) + Binv * model.K()).norm(), 1e-9 * (Binv * model.K()).norm());
  EXPECT_LT((lin.Bc.bottomRows(4) - Binv * model.A()).norm(), 1e-9 * (Binv * model.A()).norm());
  EXPECT_LT((lin.wc.tail(4) + Binv * (data.c + data.g)).norm(), 1e-9 * (Binv * data.g).norm());
  // The affine term is what makes the prediction match the nonlinear acceleration.
  Eigen::VectorXd u(4), ddq(4);
  u << 1e3, 2e3, -3e3, 4e3;
  ForwardDynamics(model, data, q, dq, u, Eigen::VectorXd(), ddq);
  Eigen::VectorXd x(8);
  x << q, dq;
  const Eigen::VectorXd xdot = lin.Ac * x + lin.Bc * u + lin.wc;
  EXPECT_LT((xdot.tail(4) - ddq).norm(), 1e-9 * ddq.norm());
}

// Without the affine term (the lab's code) w is zero in continuous and discrete time, the rest of
// the model is unchanged, and the prediction then misses the nonlinear acceleration by exactly
// B⁻¹(c + g): the term it leaves out.
TEST(LinearModel, WithoutTheAffineTermOnlyWIsZero) {
  ArmModel model = MakeArm(2, 1);
  ArmData data = model.MakeData();
  LinearModelOptions off;
  off.affine_term = false;
  for (bool gravity : {false, true}) {
    LinearModelOptions on_options, off_options = off;
    on_options.linearize_gravity = off_options.linearize_gravity = gravity;
    LinearModelWorkspace ws_on(model, on_options), ws_off(model, off_options);
    LinearModel on, without;
    ws_on.Allocate(&on);
    ws_off.Allocate(&without);
    Eigen::VectorXd q(4), dq(4);
    q << 0.3, -0.2, 0.5, 0.1;
    dq << 0.1, 0.2, -0.3, 0.4;
    UpdateModel(model, data, q, dq);
    Discretize(model, data, 0.05, ws_on, &on);
    Discretize(model, data, 0.05, ws_off, &without);
    ASSERT_GT(on.wc.norm(), 1.0);
    EXPECT_EQ(without.wc.norm(), 0.0);
    EXPECT_EQ(without.wd.norm(), 0.0);
    EXPECT_EQ(without.Ac, on.Ac);
    EXPECT_EQ(without.Bc, on.Bc);
    EXPECT_LT((without.Ad - on.Ad).norm(), 1e-12 * on.Ad.norm());
    EXPECT_LT((without.Bd - on.Bd).norm(), 1e-12 * on.Bd.norm());
  }
}

// The pressure-state rows against formulas computed here: ṗ = (u − p)/τ, so A_c's pressure block
// is −I/τ, B_c's is I/τ, the q̈ rows take B⁻¹A from the pressures (not from u); held over T the
// pressure block is e^{−T/τ} I and B_d's is (1 − e^{−T/τ}) I, and the pressures do not depend on
// q or q̇. A state x = (q, q̇, p) with u = p is the same acceleration as the model without
// pressure states driven by u.
TEST(LinearModel, PressureStateRowsFollowTheFirstOrderLag) {
  ArmModel model = MakeArm(2, 1);
  ArmData data = model.MakeData();
  LinearModelOptions o;
  o.pressure_states = true;
  o.pressure_tau_s = 0.07;
  LinearModelWorkspace ws(model, o), ws_plain(model, {});
  LinearModel lin, plain, disc;
  Eigen::VectorXd q(4), dq(4), u(4);
  q << 0.3, -0.2, 0.5, 0.1;
  dq << 0.1, 0.2, -0.3, 0.4;
  u << 1e3, 2e3, -3e3, 4e3;
  UpdateModel(model, data, q, dq);
  Linearize(model, data, ws, &lin);
  Linearize(model, data, ws_plain, &plain);
  ASSERT_EQ(lin.nx(), 12);
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(4, 4);
  const Eigen::MatrixXd Binv_A = data.B.inverse() * model.A();
  EXPECT_LT((lin.Ac.block(8, 8, 4, 4) + I / 0.07).norm(), 1e-12);
  EXPECT_LT(lin.Ac.block(8, 0, 4, 8).norm(), 1e-15);
  EXPECT_LT((lin.Bc.block(8, 0, 4, 4) - I / 0.07).norm(), 1e-12);
  EXPECT_LT(lin.Bc.topRows(8).norm(), 1e-15);  // u reaches the arm only through p
  EXPECT_LT((lin.Ac.block(4, 8, 4, 4) - Binv_A).norm(), 1e-9 * Binv_A.norm());
  Eigen::VectorXd x(12), x8(8);
  x << q, dq, u;
  x8 << q, dq;
  const Eigen::VectorXd a_p = (lin.Ac * x + lin.wc).segment(4, 4);
  const Eigen::VectorXd a_u = (plain.Ac * x8 + plain.Bc * u + plain.wc).tail(4);
  EXPECT_LT((a_p - a_u).norm(), 1e-9 * a_u.norm());
  const double T = 0.05, decay = std::exp(-T / 0.07);
  DiscretizeLinearized(lin, T, ws, &disc);
  EXPECT_LT((disc.Ad.block(8, 8, 4, 4) - decay * I).norm(), 1e-12);
  EXPECT_LT(disc.Ad.block(8, 0, 4, 8).norm(), 1e-14);
  EXPECT_LT((disc.Bd.block(8, 0, 4, 4) - (1 - decay) * I).norm(), 1e-12);
}

// The generalized-force disturbance input: E_c = [0; B⁻¹] (with and without pressure states),
// and its hold E_d against RK4 of ẋ = A_c x + E_c d from x = 0 over one sample time, while A_d,
// B_d, w_d stay those of the model without it.
TEST(LinearModel, DisturbanceInputIsTheHoldOfTheInverseMassMatrix) {
  ArmModel model = MakeArm(2, 1);
  ArmData data = model.MakeData();
  Eigen::VectorXd q(4), dq(4);
  q << 0.3, -0.2, 0.5, 0.1;
  dq << 0.1, 0.2, -0.3, 0.4;
  UpdateModel(model, data, q, dq);
  const Eigen::MatrixXd Binv = data.B.inverse();
  for (bool pressure_states : {false, true}) {
    LinearModelOptions plain;
    plain.pressure_states = pressure_states;
    plain.linearize_gravity = true;
    LinearModelOptions with = plain;
    with.disturbance_input = true;
    LinearModelWorkspace ws0(model, plain), ws1(model, with);
    LinearModel a, b;
    const double ts = 1.0 / 15;
    Discretize(model, data, ts, ws0, &a);
    Discretize(model, data, ts, ws1, &b);
    ASSERT_EQ(b.Ed.cols(), 4);
    EXPECT_EQ(a.Ed.cols(), 0);
    EXPECT_LT((b.Ec.middleRows(4, 4) - Binv).norm(), 1e-12 * Binv.norm());
    EXPECT_EQ(b.Ec.topRows(4).norm(), 0);
    if (pressure_states) {
      EXPECT_EQ(b.Ec.bottomRows(4).norm(), 0);
    }
    EXPECT_LT((a.Ad - b.Ad).norm(), 1e-12 * a.Ad.norm());
    EXPECT_LT((a.Bd - b.Bd).norm(), 1e-12 * a.Bd.norm());
    EXPECT_LT((a.wd - b.wd).norm(), 1e-12 * a.wd.norm());
    Eigen::VectorXd d(4);
    d << 0.01, -0.02, 0.005, 0.003;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(b.nx());
    const int n = 2000;
    const double h = ts / n;
    auto f = [&](const Eigen::VectorXd& y) { return Eigen::VectorXd(b.Ac * y + b.Ec * d); };
    for (int i = 0; i < n; ++i) {
      const Eigen::VectorXd k1 = f(x), k2 = f(x + h / 2 * k1), k3 = f(x + h / 2 * k2),
                            k4 = f(x + h * k3);
      x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    EXPECT_LT((b.Ed * d - x).norm(), 1e-9 * x.norm()) << pressure_states;
  }
}

TEST(LinearModel, RejectsBadOptions) {
  ArmModel model = MakeArm(2, 1);
  LinearModelOptions o;
  o.pressure_states = true;
  o.pressure_tau_s = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THROW(LinearModelWorkspace(model, o), std::invalid_argument);
}

}  // namespace
}  // namespace softmpc

namespace softmpc {
namespace {

// At a bent rest state (q₀ ≠ 0 held by its static pressure u₀, so the offset B⁻¹ (∂g/∂q) q₀ in w
// is not zero and its sign matters; at rest the right-hand side vanishes, so the q-dependence of
// B⁻¹ drops out of the first-order term): at x = (q₀, 0) the linear model gives the true
// acceleration (zero), and a small step δ away from q₀ is predicted to second order; without the
// gravity term the first-order change is wrong.
TEST(LinearModel, GravityLinearisationIsTheFirstOrderExpansionAtRest) {
  ArmModel model = testing::MakeArm(2, 1);
  ArmData data = model.MakeData();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(4), none;
  Eigen::VectorXd q0(4), u(4);
  q0 << 0.4, -0.25, 0.6, 0.3;
  StaticPseudoPressure(model, data, q0, u);
  UpdateModel(model, data, q0, zero);
  LinearModelOptions with_gravity;
  with_gravity.linearize_gravity = true;
  LinearModelWorkspace ws_g(model, with_gravity), ws_p(model, {});
  LinearModel lin_g, lin_p;
  Linearize(model, data, ws_g, &lin_g);
  Linearize(model, data, ws_p, &lin_p);
  auto predicted = [&](const LinearModel& lin, const Eigen::VectorXd& q) {
    Eigen::VectorXd x(8);
    x << q, zero;
    return Eigen::VectorXd((lin.Ac * x + lin.Bc * u + lin.wc).tail(4));
  };
  auto truth = [&](const Eigen::VectorXd& q) {
    Eigen::VectorXd ddq(4);
    UpdateModel(model, data, q, zero);
    ForwardDynamics(model, data, q, zero, u, none, ddq);
    return ddq;
  };
  const Eigen::VectorXd a0 = truth(q0);
  EXPECT_LT(a0.norm(), 1e-9);  // u₀ holds q₀
  EXPECT_LT(predicted(lin_g, q0).norm(), 1e-9);
  EXPECT_LT(predicted(lin_p, q0).norm(), 1e-9);  // both exact at q₀
  Eigen::VectorXd dq(4);
  dq << 1e-3, -2e-3, 3e-3, 1e-3;
  const Eigen::VectorXd change = truth(q0 + dq) - a0;
  const Eigen::VectorXd err_g = predicted(lin_g, q0 + dq) - a0 - change;
  const Eigen::VectorXd err_p = predicted(lin_p, q0 + dq) - a0 - change;
  std::cout << "[metrics] relative error of the first-order change: linearised gravity "
            << err_g.norm() / change.norm() << ", frozen gravity " << err_p.norm() / change.norm()
            << "\n";
  EXPECT_LT(err_g.norm(), 1e-2 * change.norm());  // measured 0.27 %: second order in |δ|
  EXPECT_GT(err_p.norm(), 0.05 * change.norm());  // measured 9.9 %: gravity's term missing
  // Halving δ quarters the error: the residual is second order.
  const Eigen::VectorXd change_half = truth(q0 + 0.5 * dq) - a0;
  const double err_half = (predicted(lin_g, q0 + 0.5 * dq) - a0 - change_half).norm();
  EXPECT_NEAR(err_half / err_g.norm(), 0.25, 0.05);
  // The continuous part discretised once and held over each of two sample times equals
  // Discretize at that sample time.
  for (double ts : {0.02, 0.05}) {
    LinearModel held, direct;
    DiscretizeLinearized(lin_g, ts, ws_g, &held);
    UpdateModel(model, data, q0, zero);
    Discretize(model, data, ts, ws_g, &direct);
    EXPECT_LT((held.Ad - direct.Ad).norm(), 1e-12) << ts;
    EXPECT_LT((held.Bd - direct.Bd).norm(), 1e-12 * direct.Bd.norm()) << ts;
    EXPECT_LT((held.wd - direct.wd).norm(), 1e-12 * std::max(1.0, direct.wd.norm())) << ts;
  }
}

}  // namespace
}  // namespace softmpc

namespace softmpc {
namespace {

// Our Padé-13 scaling-and-squaring exponential against Eigen's independent implementation
// (unsupported/MatrixFunctions, which also picks lower Padé degrees for small norms), on random
// matrices from ‖A‖₁ ≈ 1e-3 (no scaling) to ≈ 1e3 (ten squarings), and against closed forms:
// exp of a nilpotent matrix is its finite Taylor series, exp(diag) = diag(exp).
TEST(MatrixExponential, AgreesWithEigenAndClosedForms) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  MatrixExponentialWorkspace ws;
  for (int size : {1, 3, 8, 17}) {
    for (double norm : {1e-3, 0.5, 5.0, 60.0, 1e3}) {
      Eigen::MatrixXd A(size, size);
      for (int i = 0; i < A.size(); ++i) A.data()[i] = n(rng);
      A *= norm / A.cwiseAbs().colwise().sum().maxCoeff();
      // A stable-ish spectrum for the large norms (exp of +1e3 overflows): shift left.
      if (norm > 10) A.diagonal().array() -= norm;
      Eigen::MatrixXd ours;
      ws.Compute(A, &ours);
      const Eigen::MatrixXd eigen = A.exp();
      const double scale = std::max(1e-300, eigen.cwiseAbs().maxCoeff());
      EXPECT_LT((ours - eigen).cwiseAbs().maxCoeff() / scale, 1e-11)
          << "size " << size << ", norm " << norm;
    }
  }
  // Nilpotent: strictly upper triangular N (N⁴ = 0 for 4×4), exp N = I + N + N²/2 + N³/6.
  Eigen::Matrix4d N = Eigen::Matrix4d::Zero();
  N(0, 1) = 3, N(0, 3) = -2, N(1, 2) = 7, N(2, 3) = 0.5, N(1, 3) = 4;
  const Eigen::Matrix4d taylor = Eigen::Matrix4d::Identity() + N + N * N / 2 + N * N * N / 6;
  Eigen::MatrixXd e;
  ws.Compute(N, &e);
  EXPECT_LT((e - taylor).cwiseAbs().maxCoeff(), 1e-12 * taylor.cwiseAbs().maxCoeff());
  Eigen::MatrixXd D = Eigen::Vector3d(-40.0, 0.0, 2.5).asDiagonal();
  ws.Compute(D, &e);
  EXPECT_NEAR(e(0, 0), std::exp(-40.0), 1e-12 * std::exp(-40.0));
  EXPECT_NEAR(e(1, 1), 1.0, 1e-15);
  EXPECT_NEAR(e(2, 2), std::exp(2.5), 1e-13 * std::exp(2.5));
  EXPECT_EQ(e(0, 1), 0.0);
  // Non-finite input: NaN out, not a silent number.
  D(0, 0) = NAN;
  ws.Compute(D, &e);
  EXPECT_TRUE(e.array().isNaN().all());
}

// The block form of a zero-order hold's exponential against the full exponential of the same
// augmented matrix (an independent computation: Eigen's MatrixFunctions) and a closed form:
// for F = diag(f), H = diag((e^f − 1) / f) G. Sizes and norms as above, from ‖M‖₁ ≈ 1e-3 (no
// squaring) to ≈ 1e3 (ten squarings), with G's columns the largest in some cases (they set s).
TEST(MatrixExponential, AugmentedBlockFormIsTheFullExponentialsTopRows) {
  std::mt19937_64 rng(8);
  std::normal_distribution<double> n(0.0, 1.0);
  MatrixExponentialWorkspace ws;
  for (int size : {1, 3, 8, 12}) {
    for (int p : {1, 4, 9}) {
      for (double norm : {1e-3, 0.5, 5.0, 60.0, 1e3}) {
        for (double g_weight : {0.1, 10.0}) {
          Eigen::MatrixXd F(size, size), G(size, p);
          for (int i = 0; i < F.size(); ++i) F.data()[i] = n(rng);
          for (int i = 0; i < G.size(); ++i) G.data()[i] = n(rng);
          F *= norm / F.cwiseAbs().colwise().sum().maxCoeff();
          G *= g_weight * norm / G.cwiseAbs().colwise().sum().maxCoeff();
          if (norm > 10) F.diagonal().array() -= norm;
          Eigen::MatrixXd M = Eigen::MatrixXd::Zero(size + p, size + p);
          M.topLeftCorner(size, size) = F;
          M.topRightCorner(size, p) = G;
          const Eigen::MatrixXd full = M.exp();
          Eigen::MatrixXd E, H;
          ws.ComputeAugmented(F, G, &E, &H);
          const double scale = std::max(1e-300, full.topRows(size).cwiseAbs().maxCoeff());
          EXPECT_LT((E - full.topLeftCorner(size, size)).cwiseAbs().maxCoeff() / scale, 1e-11)
              << "size " << size << ", p " << p << ", norm " << norm;
          EXPECT_LT((H - full.topRightCorner(size, p)).cwiseAbs().maxCoeff() / scale, 1e-11)
              << "size " << size << ", p " << p << ", norm " << norm;
        }
      }
    }
  }
  const Eigen::Vector3d f(-40.0, 1e-9, 2.5);
  Eigen::MatrixXd G(3, 2);
  G << 1, 2, -3, 4, 5, -6;
  Eigen::MatrixXd E, H;
  ws.ComputeAugmented(Eigen::MatrixXd(f.asDiagonal()), G, &E, &H);
  for (int i = 0; i < 3; ++i) {
    const double phi = std::expm1(f[i]) / f[i];
    for (int j = 0; j < 2; ++j) EXPECT_NEAR(H(i, j), phi * G(i, j), 1e-13 * std::abs(G(i, j)) * std::max(1.0, phi));
    EXPECT_NEAR(E(i, i), std::exp(f[i]), 1e-13 * std::max(1.0, std::exp(f[i])));
  }
  G(1, 1) = INFINITY;
  ws.ComputeAugmented(Eigen::MatrixXd(f.asDiagonal()), G, &E, &H);
  EXPECT_TRUE(E.array().isNaN().all() && H.array().isNaN().all());
  EXPECT_THROW(ws.ComputeAugmented(Eigen::MatrixXd::Zero(3, 2), G, &E, &H), std::invalid_argument);
}

}  // namespace
}  // namespace softmpc
