#include "model/arm_model.h"

#include <cmath>
#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>

#include "model/arm_data.h"
#include "model/kdl_workspace.h"

namespace softmpc {

Eigen::Matrix<double, 2, 3> DefaultChamberDirections() {
  Eigen::Matrix<double, 2, 3> C;
  const double s = std::sqrt(3.0) / 2.0;
  C << 1.0, -0.5, -0.5, 0.0, s, -s;
  return C;
}

ArmModel ArmModel::FromYaml(const std::filesystem::path& file) {
  return FromParams(LoadArmParams(file), file.string());
}

namespace {

KDL::RotationalInertia CylinderInertia(double m, double length, double radius) {
  const double ixx = m * (3.0 * radius * radius + length * length) / 12.0;
  return KDL::RotationalInertia(ixx, ixx, 0.5 * m * radius * radius, 0, 0, 0);
}

}  // namespace

ArmModel ArmModel::FromParams(const ArmParams& params, const std::string& source) {
  ValidateArmParams(params, source);
  ArmModel m;
  m.params_ = params;
  const int nseg = static_cast<int>(params.segments.size());
  for (int s = 0; s < nseg; ++s) {
    const auto& sp = params.segments[s];
    m.segment_first_section_.push_back(m.num_sections_);
    for (int i = 0; i < sp.sections; ++i) {
      m.section_segment_.push_back(s);
      m.section_length_.push_back(sp.length_m / sp.sections);
      m.section_mass_.push_back(sp.mass_kg / sp.sections);
      // Diameter varies linearly along the segment; a section takes its mean radius.
      const double d0 = sp.diameter_base_m + (sp.diameter_top_m - sp.diameter_base_m) * i / sp.sections;
      const double d1 =
          sp.diameter_base_m + (sp.diameter_top_m - sp.diameter_base_m) * (i + 1) / sp.sections;
      m.section_radius_.push_back(0.25 * (d0 + d1));
    }
    m.num_sections_ += sp.sections;
  }
  const int nq = m.nq(), nu = m.nu();
  m.K_.setZero(nq, nq);
  m.D_.setZero(nq, nq);
  m.A_.setZero(nq, nu);
  m.A_chambers_.setZero(nq, m.num_chambers());
  for (int i = 0; i < m.num_sections_; ++i) {
    const int s = m.section_segment_[i];
    const auto& sp = params.segments[s];
    const double S = sp.sections;
    m.K_.block<2, 2>(2 * i, 2 * i).diagonal().setConstant(S * sp.stiffness_nm_per_rad);
    m.D_.block<2, 2>(2 * i, 2 * i).diagonal().setConstant(S * sp.damping_nms_per_rad);
    m.A_.block<2, 2>(2 * i, 2 * s).diagonal().setConstant(sp.actuation_gain_nm_per_pa);
    m.A_chambers_.block<2, 3>(2 * i, 3 * s) = sp.actuation_gain_nm_per_pa * sp.chamber_directions;
  }

  // The augmented rigid linkage, 8 joints per section (see arm_model.h).
  auto chain = std::make_shared<KDL::Chain>();
  const KDL::Vector down(0, 0, -1);
  for (int s = 0; s < nseg; ++s) {
    const auto& sp = params.segments[s];
    for (int i = m.segment_first_section_[s]; i < m.segment_first_section_[s] + sp.sections; ++i) {
      chain->addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotX)));
      chain->addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotY)));
      chain->addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ)));
      // Half chord to the body at the chord midpoint; the body's inertia sits at the end
      // frame of this segment (KDL expresses a segment's inertia in its tip frame).
      const double mass = m.section_mass_[i];
      chain->addSegment(KDL::Segment(
          KDL::Joint(KDL::Vector::Zero(), down, KDL::Joint::TransAxis), KDL::Frame::Identity(),
          KDL::RigidBodyInertia(mass, KDL::Vector::Zero(),
                                CylinderInertia(mass, m.section_length_[i], m.section_radius_[i]))));
      chain->addSegment(
          KDL::Segment(KDL::Joint(KDL::Vector::Zero(), down, KDL::Joint::TransAxis)));
      chain->addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotX)));
      chain->addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotY)));
      chain->addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ)));
    }
    if (sp.connector_length_m > 0 || sp.connector_mass_kg > 0) {
      const double lc = sp.connector_length_m;
      chain->addSegment(KDL::Segment(
          KDL::Joint(KDL::Joint::None), KDL::Frame(KDL::Vector(0, 0, -lc)),
          KDL::RigidBodyInertia(sp.connector_mass_kg, KDL::Vector(0, 0, 0.5 * lc),
                                CylinderInertia(sp.connector_mass_kg, lc, 0.5 * sp.diameter_top_m))));
    }
  }
  m.chain_ = std::move(chain);
  return m;
}

ArmData::ArmData() = default;
ArmData::ArmData(ArmData&&) noexcept = default;
ArmData& ArmData::operator=(ArmData&&) noexcept = default;
ArmData::~ArmData() = default;

ArmData ArmModel::MakeData() const {
  ArmData d;
  const int nq = this->nq(), nxi = this->nxi(), nseg = num_segments();
  d.frames.assign(1 + num_sections_ + nseg, Eigen::Isometry3d::Identity());
  d.frame_of_segment_end.assign(nseg, 0);
  int f = 0;
  for (int s = 0; s < nseg; ++s) {
    f += params_.segments[s].sections + 1;
    d.frame_of_segment_end[s] = f;
  }
  d.tip_jacobian.setZero(3, nq);
  d.segment_end_jacobians.assign(nseg, Eigen::MatrixXd::Zero(3, nq));
  d.section_transforms.resize(num_sections_);
  d.section_base.assign(num_sections_, Eigen::Isometry3d::Identity());
  d.q.setZero(nq);
  d.dq.setZero(nq);
  d.xi.setZero(nxi);
  d.dxi.setZero(nxi);
  d.Jm.setZero(nxi, nq);
  d.Jm_dot_dq.setZero(nxi);
  d.B_xi.setZero(nxi, nxi);
  d.c_xi.setZero(nxi);
  d.g_xi.setZero(nxi);
  d.B.setZero(nq, nq);
  d.c.setZero(nq);
  d.g.setZero(nq);
  d.scratch_xi_q.setZero(nxi, nq);
  d.scratch_xi.setZero(nxi);
  d.rhs.setZero(nq);
  d.llt_B = Eigen::LLT<Eigen::MatrixXd>(nq);
  d.kdl = std::make_unique<ArmData::Kdl>();
  d.kdl->chain = chain_;
  d.kdl->dyn = std::make_unique<KDL::ChainDynParam>(*chain_, KDL::Vector(0, 0, -gravity()));
  d.kdl->xi.resize(nxi);
  d.kdl->dxi.resize(nxi);
  d.kdl->coriolis.resize(nxi);
  d.kdl->gravity.resize(nxi);
  d.kdl->mass.resize(nxi);
  return d;
}

}  // namespace softmpc
