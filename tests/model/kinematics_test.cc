#include "model/kinematics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/jntarray.hpp>

#include "model/dynamics.h"
#include "tests/model/test_arms.h"

namespace softmpc {
namespace {

using testing::MakeArm;
using testing::RandomVector;

// One straight-chord section, no connector: the arm of the closed-form PCC formulas.
ArmModel SingleSection(double length) {
  ArmParams p = LoadArmParams(testing::SopraPath());
  p.segments.resize(1);
  p.segments[0].length_m = length;
  p.segments[0].connector_length_m = 0;
  p.segments[0].connector_mass_kg = 0;
  p.valves.resize(3);
  return ArmModel::FromParams(p, "single section");
}

// Webster & Jones (2010) constant-curvature arc, written for an arm hanging along −z: bending
// angle θ in the plane at angle φ, κ = θ/L. Tip p = ((1 − cos θ)/κ · (cos φ, sin φ), −sin θ/κ),
// tip rotation R = Rz(φ) Ry(−θ) Rz(−φ).
void WebsterJones(double L, double theta, double phi, Eigen::Vector3d* p, Eigen::Matrix3d* R) {
  if (theta == 0.0) {
    *p = Eigen::Vector3d(0, 0, -L);
  } else {
    const double kappa = theta / L;
    const double half = std::sin(theta / 2);
    const double r = 2 * half * half / kappa;  // (1 − cos θ)/κ without cancellation
    *p = Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), -std::sin(theta) / kappa);
  }
  *R = (Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitZ()) *
        Eigen::AngleAxisd(-theta, Eigen::Vector3d::UnitY()) *
        Eigen::AngleAxisd(-phi, Eigen::Vector3d::UnitZ()))
           .toRotationMatrix();
}

TEST(Kinematics, MatchesClosedFormPccSection) {
  const double L = 0.125;
  ArmModel model = SingleSection(L);
  ArmData data = model.MakeData();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> th(0.0, 2.5), ph(-M_PI, M_PI);
  std::vector<double> thetas = {0.0, 1e-12, 1e-9, 1e-6, 1e-4, 9.99e-4, 1.001e-3, 1e-2, 3.0};
  for (int i = 0; i < 200; ++i) thetas.push_back(th(rng));
  for (double theta : thetas) {
    const double phi = ph(rng);
    Eigen::Vector2d q(theta * std::cos(phi), theta * std::sin(phi));
    Kinematics(model, data, q);
    Eigen::Vector3d p;
    Eigen::Matrix3d R;
    WebsterJones(L, theta, phi, &p, &R);
    EXPECT_LT((data.tip - p).norm(), 1e-14) << "theta " << theta;
    EXPECT_LT((data.frames.back().linear() - R).norm(), 1e-13) << "theta " << theta;
  }
}

TEST(Kinematics, SmallPositiveCurvatureMovesTipTowardsPositiveAxes) {
  ArmModel model = SingleSection(0.125);
  ArmData data = model.MakeData();
  Kinematics(model, data, Eigen::Vector2d(0.1, 0));
  EXPECT_GT(data.tip.x(), 0);
  EXPECT_NEAR(data.tip.y(), 0, 1e-15);
  Kinematics(model, data, Eigen::Vector2d(0, 0.1));
  EXPECT_GT(data.tip.y(), 0);
  EXPECT_NEAR(data.tip.x(), 0, 1e-15);
}

TEST(Kinematics, SplittingASectionKeepsTheArc) {
  // A segment in 3 sections of equal curvature is the same arc as one section.
  ArmModel one = MakeArm(2, 1), three = MakeArm(2, 3);
  ArmData d1 = one.MakeData(), d3 = three.MakeData();
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::VectorXd q = RandomVector(rng, 4, 1.2);
    Eigen::VectorXd q3(12);
    for (int s = 0; s < 2; ++s)
      for (int i = 0; i < 3; ++i) q3.segment<2>(6 * s + 2 * i) = q.segment<2>(2 * s) / 3.0;
    Kinematics(one, d1, q);
    Kinematics(three, d3, q3);
    EXPECT_LT((d1.tip - d3.tip).norm(), 1e-14);
    EXPECT_LT((d1.frames.back().linear() - d3.frames.back().linear()).norm(), 1e-13);
  }
}

TEST(Kinematics, TipJacobianMatchesCentralDifferences) {
  for (int sections : {1, 3}) {
    ArmModel model = MakeArm(3, sections);
    ArmData data = model.MakeData(), fd = model.MakeData();
    std::mt19937_64 rng(3);
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::VectorXd q = trial == 0 ? Eigen::VectorXd::Zero(model.nq())
                                     : RandomVector(rng, model.nq(), trial < 5 ? 1e-4 : 1.0);
      Kinematics(model, data, q);
      const double h = 1e-6;
      for (int j = 0; j < model.nq(); ++j) {
        Eigen::VectorXd qp = q, qm = q;
        qp(j) += h;
        qm(j) -= h;
        Kinematics(model, fd, qp);
        const Eigen::Vector3d ep = fd.tip;
        std::vector<Eigen::Vector3d> sp;
        for (auto idx : fd.frame_of_segment_end) sp.push_back(fd.frames[idx].translation());
        Kinematics(model, fd, qm);
        const Eigen::Vector3d num = (ep - fd.tip) / (2 * h);
        EXPECT_LT((data.tip_jacobian.col(j) - num).norm(), 1e-8) << "column " << j;
        for (int s = 0; s < model.num_segments(); ++s) {
          const Eigen::Vector3d nums =
              (sp[s] - fd.frames[fd.frame_of_segment_end[s]].translation()) / (2 * h);
          EXPECT_LT((data.segment_end_jacobians[s].col(j) - nums).norm(), 1e-8);
        }
      }
    }
  }
}

TEST(Kinematics, JacobianIsContinuousThroughStraight) {
  ArmModel model = MakeArm(2, 1);
  ArmData data = model.MakeData();
  Kinematics(model, data, Eigen::VectorXd::Zero(4));
  const Eigen::MatrixXd J0 = data.tip_jacobian;
  ASSERT_TRUE(J0.allFinite());
  for (double eps : {1e-3, 1e-5, 1e-8, 1e-12}) {
    Eigen::VectorXd q = Eigen::VectorXd::Constant(4, eps);
    Kinematics(model, data, q);
    EXPECT_LT((data.tip_jacobian - J0).norm(), 2.0 * eps + 1e-14);  // Lipschitz, no jump
  }
}

TEST(Linkage, ReproducesPccTipPose) {
  for (int sections : {1, 3}) {
    ArmModel model = MakeArm(3, sections);
    ArmData data = model.MakeData();
    KDL::ChainFkSolverPos_recursive fk(model.chain());
    KDL::JntArray xi(model.nxi());
    KDL::Frame frame;
    std::mt19937_64 rng(4);
    for (int trial = 0; trial < 100; ++trial) {
      Eigen::VectorXd q = RandomVector(rng, model.nq(), trial < 10 ? 1e-5 : 2.0 / sections);
      Kinematics(model, data, q);
      Dynamics(model, data, q, Eigen::VectorXd::Zero(model.nq()));
      xi.data = data.xi;
      ASSERT_GE(fk.JntToCart(xi, frame), 0);
      Eigen::Vector3d p(frame.p.x(), frame.p.y(), frame.p.z());
      Eigen::Matrix3d R;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) R(i, j) = frame.M(i, j);
      EXPECT_LT((p - data.tip).norm(), 1e-12);
      EXPECT_LT((R - data.frames.back().linear()).norm(), 1e-12);
    }
  }
}

}  // namespace
}  // namespace softmpc
