#include "model/dynamics.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "model/kinematics.h"
#include "model/statics.h"
#include "tests/model/test_arms.h"

namespace softmpc {
namespace {

using testing::MakeArm;
using testing::RandomVector;

struct ArmCase {
  int segments, sections;
};
class DynamicsOnArms : public ::testing::TestWithParam<ArmCase> {};

TEST_P(DynamicsOnArms, MassMatrixIsSymmetricPositiveDefinite) {
  ArmModel model = MakeArm(GetParam().segments, GetParam().sections);
  ArmData data = model.MakeData();
  std::mt19937_64 rng(10);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::VectorXd q = trial == 0 ? Eigen::VectorXd::Zero(model.nq()) : RandomVector(rng, model.nq(), 1.5);
    Eigen::VectorXd dq = RandomVector(rng, model.nq(), 2.0);
    Dynamics(model, data, q, dq);
    EXPECT_LT((data.B - data.B.transpose()).norm(), 1e-12 * data.B.norm());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(data.B);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
  }
}

TEST_P(DynamicsOnArms, GravityIsGradientOfPointMassPotential) {
  ArmModel model = MakeArm(GetParam().segments, GetParam().sections);
  ArmData data = model.MakeData();
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd q = trial == 0 ? Eigen::VectorXd::Zero(model.nq()) : RandomVector(rng, model.nq(), 1.5);
    Dynamics(model, data, q, Eigen::VectorXd::Zero(model.nq()));
    const double h = 1e-6;
    for (int j = 0; j < model.nq(); ++j) {
      Eigen::VectorXd qp = q, qm = q;
      qp(j) += h;
      qm(j) -= h;
      const double num = (GravityPotential(model, qp) - GravityPotential(model, qm)) / (2 * h);
      EXPECT_NEAR(data.g(j), num, 1e-8) << "entry " << j;
    }
  }
}

// The gravity-only pass (what the linearisation differences) is Dynamics' g exactly, on a data
// that Dynamics never filled and on one it filled at another state (no stale B or c is read).
TEST_P(DynamicsOnArms, GravityTorqueIsDynamicsGravityBitForBit) {
  ArmModel model = MakeArm(GetParam().segments, GetParam().sections);
  ArmData full = model.MakeData(), fresh = model.MakeData(), reused = model.MakeData();
  std::mt19937_64 rng(12);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = RandomVector(rng, model.nq(), 1.5);
    const Eigen::VectorXd dq = RandomVector(rng, model.nq(), 2.0);
    Dynamics(model, full, q, dq);
    Dynamics(model, reused, RandomVector(rng, model.nq(), 1.5), dq);
    GravityTorque(model, reused, q);
    GravityTorque(model, fresh, q);
    for (int j = 0; j < model.nq(); ++j) {
      EXPECT_EQ(fresh.g(j), full.g(j)) << "entry " << j;
      EXPECT_EQ(reused.g(j), full.g(j)) << "entry " << j;
    }
    EXPECT_GT(full.g.norm(), 0.0);
  }
}

TEST_P(DynamicsOnArms, MapJacobiansMatchFiniteDifferences) {
  ArmModel model = MakeArm(GetParam().segments, GetParam().sections);
  ArmData data = model.MakeData(), fd = model.MakeData();
  std::mt19937_64 rng(12);
  const int nq = model.nq();
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::VectorXd q = RandomVector(rng, nq, trial == 0 ? 1e-4 : 1.5);
    Eigen::VectorXd dq = RandomVector(rng, nq, 2.0);
    Dynamics(model, data, q, dq);
    const double h = 1e-6;
    for (int j = 0; j < nq; ++j) {
      Eigen::VectorXd qp = q, qm = q;
      qp(j) += h;
      qm(j) -= h;
      Dynamics(model, fd, qp, dq);
      Eigen::VectorXd xp = fd.xi;
      Dynamics(model, fd, qm, dq);
      EXPECT_LT((data.Jm.col(j) - (xp - fd.xi) / (2 * h)).norm(), 1e-8);
    }
    // J̇_m q̇ = d/dt (J_m(q + t q̇) q̇) at t = 0.
    Dynamics(model, fd, q + h * dq, dq);
    Eigen::VectorXd vp = fd.Jm * dq;
    Dynamics(model, fd, q - h * dq, dq);
    Eigen::VectorXd vm = fd.Jm * dq;
    EXPECT_LT((data.Jm_dot_dq - (vp - vm) / (2 * h)).norm(), 1e-6);
  }
}

TEST_P(DynamicsOnArms, CoriolisIsConsistentWithMassMatrix) {
  // For any Lagrangian system q̇ᵀ c(q, q̇) = ½ q̇ᵀ Ḃ q̇ (Ḃ − 2C is skew). Dropping J̇_m q̇ breaks it.
  ArmModel model = MakeArm(GetParam().segments, GetParam().sections, 0.0);
  ArmData data = model.MakeData(), fd = model.MakeData();
  std::mt19937_64 rng(13);
  const int nq = model.nq();
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd q = RandomVector(rng, nq, 1.5);
    Eigen::VectorXd dq = RandomVector(rng, nq, 3.0);
    Dynamics(model, data, q, dq);
    const double h = 1e-6;
    Dynamics(model, fd, q + h * dq, dq);
    Eigen::MatrixXd Bp = fd.B;
    Dynamics(model, fd, q - h * dq, dq);
    const Eigen::MatrixXd Bdot = (Bp - fd.B) / (2 * h);
    const double lhs = dq.dot(data.c);
    const double rhs = 0.5 * dq.dot(Bdot * dq);
    EXPECT_NEAR(lhs, rhs, 1e-7 * (std::abs(rhs) + 1e-6));
    // The J̇_m q̇ contribution is not negligible: without it the identity fails.
    const double without = dq.dot(data.Jm.transpose() * data.c_xi);
    EXPECT_GT(std::abs(without - rhs), 1e-3 * std::abs(rhs));
  }
}

INSTANTIATE_TEST_SUITE_P(Arms, DynamicsOnArms,
                         ::testing::Values(ArmCase{2, 1}, ArmCase{2, 2}, ArmCase{2, 3}, ArmCase{3, 1},
                                           ArmCase{3, 3}));  // {2, 2}: the underactuated SoPrA

// Integrate the free, undamped arm with classical RK4 and a small step: total energy is
// conserved to the integrator's accuracy only if B, c and g belong to one Lagrangian.
// Both shipped SoPrA layouts: one section per segment, and the underactuated two.
TEST(Dynamics, FreeUndampedMotionConservesEnergy) {
  for (const char* file : {"sopra.yaml", "sopra_underactuated.yaml"}) {
  SCOPED_TRACE(file);
  ArmParams p = LoadArmParams(std::string(SOFTMPC_SOURCE_DIR) + "/config/arms/" + file);
  for (auto& s : p.segments) s.damping_nms_per_rad = 0;
  ArmModel model = ArmModel::FromParams(p, "undamped");
  ArmData data = model.MakeData();
  const int nq = model.nq();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2 * nq);
  if (nq == 4) {
    x.head(4) << 0.6, -0.3, -0.8, 0.5;
  } else {
    ASSERT_EQ(nq, 8);
    x.head(8) << 0.5, -0.1, 0.1, -0.4, -0.8, 0.5, -0.2, 0.3;
  }
  const Eigen::VectorXd u = Eigen::VectorXd::Zero(model.nu()), none;
  auto f = [&](const Eigen::VectorXd& s) {
    Eigen::VectorXd ds(2 * nq), ddq(nq);
    Dynamics(model, data, s.head(nq), s.tail(nq));
    ForwardDynamics(model, data, s.head(nq), s.tail(nq), u, none, ddq);
    ds << s.tail(nq), ddq;
    return ds;
  };
  auto energy = [&](const Eigen::VectorXd& s) {
    Dynamics(model, data, s.head(nq), s.tail(nq));
    return ComputeEnergy(model, data, s.head(nq), s.tail(nq)).total();
  };
  const double e0 = energy(x);
  // |E(1 s) − E(0)| with step dt, and the largest kinetic energy on the way.
  auto drift = [&](double dt, double* max_kinetic) {
    Eigen::VectorXd s = x;
    *max_kinetic = 0;
    for (int k = 0; k < static_cast<int>(std::lround(1.0 / dt)); ++k) {
      const Eigen::VectorXd k1 = f(s), k2 = f(s + 0.5 * dt * k1), k3 = f(s + 0.5 * dt * k2),
                            k4 = f(s + dt * k3);
      s += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      Dynamics(model, data, s.head(nq), s.tail(nq));
      *max_kinetic =
          std::max(*max_kinetic, ComputeEnergy(model, data, s.head(nq), s.tail(nq)).kinetic);
    }
    return std::abs(energy(s) - e0);
  };
  double max_kinetic = 0;
  const double coarse = drift(2e-4, &max_kinetic), fine = drift(1e-4, &max_kinetic);
  EXPECT_GT(max_kinetic, 1e-3 * std::abs(e0));  // it really swung
  // The drift is the integrator's: at the round-off floor, or shrinking at RK4's order (16× per
  // halved step; a model whose B, c and g disagree leaks energy at any step).
  const double floor = 1e-8 * std::abs(e0) + 1e-10;
  EXPECT_TRUE(fine < floor || fine < coarse / 10) << "drift " << coarse << " -> " << fine;
  EXPECT_LT(fine, 10 * floor);
  }
}

TEST(Statics, EquilibriumSatisfiesBalanceAndMatchesLinearCaseWithoutGravity) {
  ArmModel model = MakeArm(2, 1);
  ArmData data = model.MakeData();
  Eigen::VectorXd u(4);
  u << 30e3, -10e3, -20e3, 25e3;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(4);
  StaticSolveResult r = SolveStaticEquilibrium(model, data, u, q);
  ASSERT_TRUE(r.converged);
  Dynamics(model, data, q, Eigen::VectorXd::Zero(4));
  EXPECT_LT((model.K() * q + data.g - model.A() * u).norm(), 1e-10);
  // Inverse: the static pressure of that q is u again.
  Eigen::VectorXd u_back(4);
  StaticPseudoPressure(model, data, q, u_back);
  EXPECT_LT((u_back - u).norm(), 1e-4);

  ArmModel flat = MakeArm(2, 1, 0.0);
  ArmData fdata = flat.MakeData();
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(4);
  ASSERT_TRUE(SolveStaticEquilibrium(flat, fdata, u, q0).converged);
  const Eigen::VectorXd expected = flat.K().inverse() * flat.A() * u;  // a u / k per segment
  EXPECT_LT((q0 - expected).norm(), 1e-10);
  EXPECT_NEAR(q0(0), 3.878e-6 * 30e3 / 0.1263, 1e-10);
}

// The underactuated SoPrA (2 sections per segment, 8 coordinates, 4 pseudo-pressures): its
// static equilibrium balances K q + g = A u, gravity bends the two halves of a segment
// differently (which a one-section model cannot represent), and the static pressure of that q is
// u again.
TEST(Statics, UnderactuatedArmBalancesAndBendsItsHalvesDifferently) {
  const ArmModel model =
      ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra_underactuated.yaml");
  ASSERT_EQ(model.nq(), 8);
  ASSERT_EQ(model.nu(), 4);
  ArmData data = model.MakeData();
  Eigen::VectorXd u(4);
  u << 30e3, -10e3, -20e3, 25e3;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(8);
  ASSERT_TRUE(SolveStaticEquilibrium(model, data, u, q).converged);
  Dynamics(model, data, q, Eigen::VectorXd::Zero(8));
  EXPECT_LT((model.K() * q + data.g - model.A() * u).norm(), 1e-10);
  EXPECT_GT((q.segment<2>(0) - q.segment<2>(2)).norm(), 1e-3) << q.transpose();
  Eigen::VectorXd u_back(4);
  StaticPseudoPressure(model, data, q, u_back);
  EXPECT_LT((u_back - u).norm(), 1e-4);
}

TEST(Statics, SplitSegmentsHaveTheSameTotalBendingWithoutGravity) {
  // Stiffness S·k per section: a segment in 3 sections bends as much in total as in 1.
  ArmModel one = MakeArm(2, 1, 0.0), three = MakeArm(2, 3, 0.0);
  ArmData d1 = one.MakeData(), d3 = three.MakeData();
  Eigen::VectorXd u(4);
  u << 20e3, 5e3, -15e3, 10e3;
  Eigen::VectorXd q1 = Eigen::VectorXd::Zero(4), q3 = Eigen::VectorXd::Zero(12);
  ASSERT_TRUE(SolveStaticEquilibrium(one, d1, u, q1).converged);
  ASSERT_TRUE(SolveStaticEquilibrium(three, d3, u, q3).converged);
  Kinematics(one, d1, q1);
  Kinematics(three, d3, q3);
  EXPECT_LT((d1.tip - d3.tip).norm(), 1e-10);
}

TEST(Reachability, DesignCirclesNeedTheStatedPressures) {
  // docs/design.md: a 10 cm circle at z = −0.26 m needs about 52 kPa peak chamber pressure at static
  // equilibrium, at z = −0.25 m about 72 kPa. The configurations reaching a tip point form a
  // one-parameter family: fix the bending-plane angle of segment 1 at a + δ, solve the tip
  // position for (θ₁, θ₂x, θ₂y) by Newton from several starts, scan δ, and keep the lowest peak
  // chamber pressure (minimum-norm chamber pressures shifted to ≥ 0).
  ArmModel model = MakeArm(2, 1);
  ArmData data = model.MakeData();
  auto peak_pressure = [&](double z, int points) {
    double peak = 0;
    for (int k = 0; k < points; ++k) {
      const double a = 2 * M_PI * k / points;
      const Eigen::Vector3d target(0.1 * std::cos(a), 0.1 * std::sin(a), z);
      double best = 1e12;
      for (double delta = -1.2; delta <= 1.2; delta += 0.1) {
        const Eigen::Vector2d d1(std::cos(a + delta), std::sin(a + delta));
        auto config = [&](const Eigen::Vector3d& v) {
          Eigen::VectorXd q(4);
          q << v(0) * d1, v(1), v(2);
          return q;
        };
        auto tip = [&](const Eigen::Vector3d& v) {
          Kinematics(model, data, config(v));
          return Eigen::Vector3d(data.tip);
        };
        for (double t1 : {0.2, 0.6, 1.0}) {
          for (double t2 : {-0.5, 0.3, 0.9}) {
            Eigen::Vector3d v(t1, t2 * std::cos(a), t2 * std::sin(a));
            for (int it = 0; it < 30; ++it) {
              const Eigen::Vector3d r = target - tip(v);
              if (r.norm() < 1e-13) break;
              Eigen::Matrix3d J;
              for (int j = 0; j < 3; ++j) {
                Eigen::Vector3d e = Eigen::Vector3d::Zero();
                e(j) = 1e-7;
                J.col(j) = (tip(v + e) - tip(v - e)) / 2e-7;
              }
              v += J.fullPivLu().solve(r);
            }
            if ((tip(v) - target).norm() > 1e-10 || v.cwiseAbs().maxCoeff() > 3) continue;
            Eigen::VectorXd u(4);
            StaticPseudoPressure(model, data, config(v), u);
            double p = 0;
            for (int s = 0; s < 2; ++s) {
              Eigen::Vector3d ps =
                  (2.0 / 3.0) * DefaultChamberDirections().transpose() * u.segment<2>(2 * s);
              p = std::max(p, ps.maxCoeff() - ps.minCoeff());
            }
            best = std::min(best, p);
          }
        }
      }
      peak = std::max(peak, best);
    }
    return peak;
  };
  const double p26 = peak_pressure(-0.26, 12), p25 = peak_pressure(-0.25, 12);
  std::printf("peak chamber pressure: z=-0.26 %.0f Pa, z=-0.25 %.0f Pa\n", p26, p25);
  // Measured by this scan (δ every 0.1 rad): 52.1 kPa and 66.0 kPa; the bands hold the scan to
  // its result. A finer scan (0.02 rad) finds 49.7 and 65.5 kPa: the true minima are a little
  // lower, and the z = −0.25 m circle stays beyond the 65 kPa limit. docs/design.md's "about
  // 72 kPa" there is a single configuration, not the family's minimum.
  EXPECT_NEAR(p26, 52.1e3, 1e3);
  EXPECT_NEAR(p25, 66.0e3, 1e3);
  EXPECT_LT(p26, model.p_max());
  EXPECT_GT(p25, model.p_max());
}

}  // namespace
}  // namespace softmpc
