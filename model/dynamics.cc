#include "model/dynamics.h"

#include <kdl/chaindynparam.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>
#include <unsupported/Eigen/AutoDiff>

#include "model/kdl_workspace.h"
#include "model/kinematics.h"
#include "model/pcc_math.h"

namespace softmpc {

namespace {

// Second-order forward mode: the outer derivative is along (θx, θy), and so is the inner one,
// so value().derivatives() is the gradient and derivatives()(j).derivatives() the Hessian row.
using Ad1 = Eigen::AutoDiffScalar<Eigen::Vector2d>;
using Ad2 = Eigen::AutoDiffScalar<Eigen::Matrix<Ad1, 2, 1>>;

Ad2 Seed(double v, int k) {
  Ad1 inner(v, Eigen::Vector2d::Unit(k));
  Eigen::Matrix<Ad1, 2, 1> d;
  d(0) = Ad1(k == 0 ? 1.0 : 0.0, Eigen::Vector2d::Zero());
  d(1) = Ad1(k == 1 ? 1.0 : 0.0, Eigen::Vector2d::Zero());
  return Ad2(inner, d);
}

}  // namespace

void SectionLinkageMap(double length, double theta_x, double theta_y, SectionMap* out) {
  const Ad2 tx = Seed(theta_x, 0), ty = Seed(theta_y, 1);
  // R_half = exp(½[ω]×) as intrinsic X-Y-Z angles: R = Rx(a)·Ry(b)·Rz(c).
  const Eigen::Matrix<Ad2, 3, 3> Rh = pcc::PlanarAxisRotation<Ad2>(Ad2(0.5 * ty), Ad2(-0.5 * tx));
  // R_half(2,2) and R_half(0,0) are positive for every bend below 180° per section, where
  // atan2(y, x) = asin(y/√(x² + y²)); Eigen's AutoDiff atan2 would allocate (its derivative
  // type is dynamic) and it has no atan.
  using std::asin;
  using std::sqrt;
  auto angle = [](const Ad2& y, const Ad2& x) { return Ad2(asin(Ad2(y / sqrt(Ad2(x * x + y * y))))); };
  const Ad2 a = angle(Ad2(-Rh(1, 2)), Rh(2, 2));
  const Ad2 b = asin(Rh(0, 2));
  const Ad2 c = angle(Ad2(-Rh(0, 1)), Rh(0, 0));
  const Ad2 s = tx * tx + ty * ty;
  const Ad2 half_chord = Ad2(0.5 * length) * pcc::SincOfSquare(Ad2(s / 4.0));
  const Ad2* xi[8] = {&a, &b, &c, &half_chord, &half_chord, &a, &b, &c};
  for (int k = 0; k < 8; ++k) {
    out->xi[k] = xi[k]->value().value();
    for (int j = 0; j < 2; ++j) {
      out->dxi[k][j] = xi[k]->value().derivatives()(j);
      for (int i = 0; i < 2; ++i) out->ddxi[k](j, i) = xi[k]->derivatives()(j).derivatives()(i);
    }
  }
}

void GravityTorque(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q) {
  SectionMap map;
  for (int i = 0; i < model.num_sections(); ++i) {
    SectionLinkageMap(model.section_length(i), q(2 * i), q(2 * i + 1), &map);
    for (int k = 0; k < 8; ++k) {
      const int r = 8 * i + k;
      data.xi(r) = map.xi[k];
      data.Jm(r, 2 * i) = map.dxi[k][0];
      data.Jm(r, 2 * i + 1) = map.dxi[k][1];
    }
  }
  ArmData::Kdl& kdl = *data.kdl;
  kdl.xi.data = data.xi;
  kdl.dyn->JntToGravity(kdl.xi, kdl.gravity);
  data.g_xi = kdl.gravity.data;
  data.g.noalias() = data.Jm.transpose() * data.g_xi;
}

void Dynamics(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
              const Eigen::Ref<const Eigen::VectorXd>& dq) {
  data.q = q;
  data.dq = dq;
  SectionMap map;
  for (int i = 0; i < model.num_sections(); ++i) {
    SectionLinkageMap(model.section_length(i), q(2 * i), q(2 * i + 1), &map);
    const Eigen::Vector2d v = dq.segment<2>(2 * i);
    for (int k = 0; k < 8; ++k) {
      const int r = 8 * i + k;
      data.xi(r) = map.xi[k];
      data.Jm(r, 2 * i) = map.dxi[k][0];
      data.Jm(r, 2 * i + 1) = map.dxi[k][1];
      data.Jm_dot_dq(r) = v.dot(map.ddxi[k] * v);
    }
  }
  data.dxi.noalias() = data.Jm * dq;

  ArmData::Kdl& kdl = *data.kdl;
  kdl.xi.data = data.xi;
  kdl.dxi.data = data.dxi;
  kdl.dyn->JntToMass(kdl.xi, kdl.mass);
  kdl.dyn->JntToCoriolis(kdl.xi, kdl.dxi, kdl.coriolis);
  kdl.dyn->JntToGravity(kdl.xi, kdl.gravity);
  data.B_xi = kdl.mass.data;
  data.c_xi = kdl.coriolis.data;
  // KDL's gravity term is the joint torque that balances gravity, i.e. ∂V/∂ξ.
  data.g_xi = kdl.gravity.data;

  data.scratch_xi_q.noalias() = data.B_xi * data.Jm;
  data.B.noalias() = data.Jm.transpose() * data.scratch_xi_q;
  data.scratch_xi = data.c_xi;
  data.scratch_xi.noalias() += data.B_xi * data.Jm_dot_dq;
  data.c.noalias() = data.Jm.transpose() * data.scratch_xi;
  data.g.noalias() = data.Jm.transpose() * data.g_xi;
}

void UpdateModel(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                 const Eigen::Ref<const Eigen::VectorXd>& dq) {
  Kinematics(model, data, q);
  Dynamics(model, data, q, dq);
}

void ForwardDynamics(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                     const Eigen::Ref<const Eigen::VectorXd>& dq,
                     const Eigen::Ref<const Eigen::VectorXd>& u,
                     const Eigen::Ref<const Eigen::VectorXd>& tau_ext,
                     Eigen::Ref<Eigen::VectorXd> ddq) {
  data.rhs.noalias() = model.A() * u;
  data.rhs -= data.c + data.g;
  data.rhs.noalias() -= model.K() * q;
  data.rhs.noalias() -= model.D() * dq;
  if (tau_ext.size() > 0) data.rhs += tau_ext;
  data.llt_B.compute(data.B);
  ddq = data.rhs;
  data.llt_B.solveInPlace(ddq);
}

double GravityPotential(const ArmModel& model, const Eigen::Ref<const Eigen::VectorXd>& q) {
  const double g = model.gravity();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double V = 0;
  int section = 0;
  for (const auto& sp : model.params().segments) {
    for (int i = 0; i < sp.sections; ++i, ++section) {
      Eigen::Matrix3d Rs, Rh;
      Eigen::Vector3d t;
      double chord;
      pcc::Section<double>(model.section_length(section), q(2 * section), q(2 * section + 1), &Rs,
                           &Rh, &chord, &t);
      const Eigen::Vector3d mid = p + R * (0.5 * t);  // chord midpoint
      V += model.section_mass(section) * g * mid.z();
      p += R * t;
      R = R * Rs;
    }
    const Eigen::Vector3d axis = R * Eigen::Vector3d(0, 0, -sp.connector_length_m);
    V += sp.connector_mass_kg * g * (p + 0.5 * axis).z();
    p += axis;
  }
  return V;
}

Energy ComputeEnergy(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                     const Eigen::Ref<const Eigen::VectorXd>& dq) {
  Energy e;
  e.kinetic = 0.5 * dq.dot(data.B * dq);
  e.elastic = 0.5 * q.dot(model.K() * q);
  e.gravity = GravityPotential(model, q);
  return e;
}

}  // namespace softmpc
