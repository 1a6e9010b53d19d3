// The Koopman MPC (controllers/koopman_mpc_controller.h): on a linear plant, with the model EDMD
// fitted from that plant's data, it commands what the MPC on the true model commands, and that is
// the minimiser of the same cost written densely (condensed over the horizon, solved by LDLT);
// whatever it is fed, every command is finite, inside the hexagons and within the rate limit.
#include "controllers/koopman_mpc_controller.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>

#include "../common/koopman_fixtures.h"
#include "controllers/factory.h"
#include "model/actuation.h"

namespace softmpc {
namespace {

using testing::LinearPlant;

KoopmanMpcOptions Options(const KoopmanModel& m, int horizon, double du_max) {
  KoopmanMpcOptions o;
  o.period_s = m.dt_s;
  o.horizon = horizon;
  o.du_max_pa = du_max;
  o.model = std::make_shared<KoopmanModel>(m);
  return o;
}

Observation Observe(const Eigen::VectorXd& q, const ArmModel& arm, const Eigen::VectorXd& u) {
  Observation o;
  o.q = q;
  o.dq = Eigen::VectorXd::Zero(q.size());
  o.chamber_pressures.resize(arm.num_chambers());
  PseudoToChamber(arm, u, o.chamber_pressures);
  return o;
}

// The cost of koopman_mpc_controller.h over U = [u_0; …; u_{N−1}] for z = q: tip C q_k against
// r_k, k = 1..N, rate and input terms; its minimiser by the normal equations.
Eigen::VectorXd DenseFirstInput(const LinearPlant& p, const KoopmanMpcOptions& o,
                                const Eigen::VectorXd& q0, const Eigen::VectorXd& u_prev,
                                const ReferencePreview& ref) {
  const int nq = static_cast<int>(p.A.rows()), nu = static_cast<int>(p.B.cols()), N = o.horizon;
  // q_k = A^k q0 + Σ_{j<k} A^{k−1−j} B u_j  →  tip_k − r_k = M_k U + m_k.
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(N * nu, N * nu);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(N * nu);
  Eigen::MatrixXd Phi = Eigen::MatrixXd::Zero(nq, N * nu);
  Eigen::VectorXd free = q0;
  for (int k = 1; k <= N; ++k) {
    Eigen::MatrixXd next = p.A * Phi;
    next.block(0, (k - 1) * nu, nq, nu) += p.B;
    Phi = next;
    free = p.A * free;
    const double w = k == N ? o.weight_tip_terminal : o.weight_tip;
    const Eigen::MatrixXd M = p.C * Phi;
    const Eigen::VectorXd m = p.C * free - ref.points[k];
    H += w * M.transpose() * M;
    g += w * M.transpose() * m;
  }
  for (int k = 0; k < N; ++k) {
    H.block(k * nu, k * nu, nu, nu) += (o.weight_du + o.weight_u) * Eigen::MatrixXd::Identity(nu, nu);
    if (k > 0) {
      H.block((k - 1) * nu, (k - 1) * nu, nu, nu) += o.weight_du * Eigen::MatrixXd::Identity(nu, nu);
      H.block(k * nu, (k - 1) * nu, nu, nu) -= o.weight_du * Eigen::MatrixXd::Identity(nu, nu);
      H.block((k - 1) * nu, k * nu, nu, nu) -= o.weight_du * Eigen::MatrixXd::Identity(nu, nu);
    }
  }
  g.head(nu) -= o.weight_du * u_prev;
  const Eigen::VectorXd U = H.ldlt().solve(-g);
  return U.head(nu);
}

TEST(KoopmanMpc, OnALinearPlantCommandsWhatTheLinearMpcOnTheTrueModelCommands) {
  const ArmModel arm = testing::ShippedArm("sopra.yaml");
  const LinearPlant plant = LinearPlant::Make(arm.nq(), arm.nu());
  const double dt = 1.0 / 15.0;
  // EDMD from the plant's own data (a constant in the dictionary too: its weights fit to 0).
  const KoopmanModel fitted = plant.Fitted(true, 300, 2, dt);
  const KoopmanModel truth = plant.TrueModel(dt);
  const int N = 8;
  // A rate limit that stays inactive: the dense minimiser is the reference.
  KoopmanMpcController a(arm, Options(fitted, N, 1e9)), b(arm, Options(truth, N, 1e9));
  Eigen::VectorXd q = Eigen::VectorXd::Zero(arm.nq()), u = Eigen::VectorXd::Zero(arm.nu());
  a.Reset(Observe(q, arm, u));
  b.Reset(Observe(q, arm, u));
  // A reachable target path: tips of the plant's steady states under small pressures.
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(arm.nq(), arm.nq());
  auto target = [&](double t) {
    Eigen::VectorXd us(arm.nu());
    for (int j = 0; j < arm.nu(); ++j) us[j] = 4e3 * std::sin(0.7 * t + j);
    return Eigen::Vector3d(plant.C * (I - plant.A).ldlt().solve(plant.B * us));
  };
  double largest = 0;
  for (int step = 0; step < 40; ++step) {
    ReferencePreview ref;
    for (int k = 0; k <= N; ++k) ref.points.push_back(target((step + k) * dt));
    const Observation obs = Observe(q, arm, u);
    const Eigen::VectorXd dense = DenseFirstInput(plant, Options(truth, N, 1e9), q, u, ref);
    const Eigen::VectorXd ua = a.Compute(obs, ref).pseudo_pressures;
    const Eigen::VectorXd ub = b.Compute(obs, ref).pseudo_pressures;
    ASSERT_FALSE(a.stats().fallback);
    ASSERT_FALSE(b.stats().fallback);
    ASSERT_FALSE(a.stats().saturated) << "the test means the constraints to stay inactive";
    const double scale = std::max(1.0, dense.cwiseAbs().maxCoeff());
    EXPECT_LT((ua - ub).cwiseAbs().maxCoeff(), 1e-6 * scale) << "step " << step;
    EXPECT_LT((ub - dense).cwiseAbs().maxCoeff(), 1e-6 * scale) << "step " << step;
    largest = std::max(largest, dense.cwiseAbs().maxCoeff());
    u = ub;
    q = plant.A * q + plant.B * u;
  }
  EXPECT_GT(largest, 1e3);  // the commands moved: the comparison is not of zeros
}

// With the limits active (a far target, a tight rate limit) both still agree, inside the limits.
TEST(KoopmanMpc, WithActiveLimitsTheFittedAndTheTrueModelAgree) {
  const ArmModel arm = testing::ShippedArm("sopra.yaml");
  const LinearPlant plant = LinearPlant::Make(arm.nq(), arm.nu());
  const double dt = 1.0 / 15.0;
  const KoopmanModel fitted = plant.Fitted(false, 300, 4, dt);
  const int N = 8;
  KoopmanMpcController a(arm, Options(fitted, N, 2000)), b(arm, Options(plant.TrueModel(dt), N, 2000));
  CommandLimiter limiter(arm, 2000, 0.0);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(arm.nq()), u = Eigen::VectorXd::Zero(arm.nu());
  a.Reset(Observe(q, arm, u));
  b.Reset(Observe(q, arm, u));
  int limited = 0;
  for (int step = 0; step < 30; ++step) {
    ReferencePreview ref;
    for (int k = 0; k <= N; ++k) ref.points.push_back(Eigen::Vector3d(0.2, -0.2, 0.1));
    const Observation obs = Observe(q, arm, u);
    const Eigen::VectorXd ua = a.Compute(obs, ref).pseudo_pressures;
    const Eigen::VectorXd ub = b.Compute(obs, ref).pseudo_pressures;
    // To the interior point's tolerance at the active constraints (1e-5 of the commands).
    EXPECT_LT((ua - ub).cwiseAbs().maxCoeff(), 1e-5 * std::max(1.0, ub.cwiseAbs().maxCoeff()))
        << "step " << step;
    EXPECT_TRUE(limiter.Admissible(u, ub)) << "step " << step;
    limited += (ub - u).cwiseAbs().maxCoeff() > 2000 - 1e-3;
    u = ub;
    q = plant.A * q + plant.B * u;
  }
  EXPECT_GT(limited, 3);  // the rate limit was active
}

// The shipped model and controller file (config/controllers/koopman_mpc.yaml) fed measurements
// that are bad in every way: each command is finite, inside the hexagons, within Δu_max of the
// last; a non-finite measurement or reference holds the last command (fallback).
TEST(KoopmanMpc, NeverEmitsANonFiniteOrOutOfLimitCommand) {
  const ArmModel arm = testing::ShippedArm("sopra_identified.yaml");
  auto c = MakeControllerFromFile(std::string(SOFTMPC_SOURCE_DIR) +
                                      "/config/controllers/koopman_mpc.yaml",
                                  arm);
  ASSERT_EQ(c->name(), "koopman_mpc");
  const auto* k = dynamic_cast<const KoopmanMpcController*>(c.get());
  ASSERT_NE(k, nullptr);
  CommandLimiter limiter(arm, 10000.0, 0.0);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(arm.nu());
  c->Reset(Observe(Eigen::VectorXd::Zero(arm.nq()), arm, u));
  int fallbacks = 0;
  for (int step = 0; step < 300; ++step) {
    Observation o;
    o.q = Eigen::VectorXd::NullaryExpr(arm.nq(), [&] { return 3.0 * uni(rng); });
    o.dq = Eigen::VectorXd::Zero(arm.nq());
    o.chamber_pressures =
        Eigen::VectorXd::NullaryExpr(arm.num_chambers(), [&] { return 1e5 * uni(rng); });
    ReferencePreview ref;
    for (int j = 0; j <= c->horizon(); ++j)
      ref.points.push_back(Eigen::Vector3d(uni(rng), uni(rng), uni(rng)) * (step % 3 ? 0.3 : 50.0));
    const int kind = step % 7;
    if (kind == 1) o.q[step % arm.nq()] = NAN;
    if (kind == 2) o.chamber_pressures[0] = INFINITY;
    if (kind == 3) ref.points[1].x() = NAN;
    if (kind == 4) ref.points.resize(1);  // too short a preview
    const Command& cmd = c->Compute(o, ref);
    ASSERT_TRUE(cmd.pseudo_pressures.allFinite()) << "step " << step;
    ASSERT_TRUE(cmd.chamber_pressures.allFinite()) << "step " << step;
    EXPECT_TRUE(limiter.Admissible(u, cmd.pseudo_pressures)) << "step " << step;
    EXPECT_GE(cmd.chamber_pressures.minCoeff(), -1e-9) << "step " << step;
    EXPECT_LE(cmd.chamber_pressures.maxCoeff(), arm.params().p_max_pa * (1 + 1e-9)) << "step " << step;
    if (kind >= 1 && kind <= 4) {
      EXPECT_TRUE(c->stats().fallback) << "step " << step;
      EXPECT_EQ(cmd.pseudo_pressures, u) << "step " << step;
    }
    fallbacks += c->stats().fallback;
    u = cmd.pseudo_pressures;
  }
  EXPECT_EQ(c->stats().fallback_count, fallbacks);
  EXPECT_GT(HexagonLoad(arm, u), 0.0);
}

TEST(KoopmanMpc, RefusesAModelOfAnotherPeriodOrArm) {
  const ArmModel arm = testing::ShippedArm("sopra.yaml");
  const LinearPlant plant = LinearPlant::Make(arm.nq(), arm.nu());
  KoopmanMpcOptions o = Options(plant.TrueModel(0.05), 5, 1e4);
  o.period_s = 1.0 / 15.0;
  EXPECT_THROW(KoopmanMpcController(arm, o), std::invalid_argument);
  const LinearPlant small = LinearPlant::Make(2, 2);
  EXPECT_THROW(KoopmanMpcController(arm, Options(small.TrueModel(0.05), 5, 1e4)),
               std::invalid_argument);
}

}  // namespace
}  // namespace softmpc
