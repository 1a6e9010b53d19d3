#include "model/kinematics.h"

#include <unsupported/Eigen/AutoDiff>

#include "model/pcc_math.h"

namespace softmpc {

namespace {
using Ad2 = Eigen::AutoDiffScalar<Eigen::Vector2d>;
}

Eigen::Matrix3d SectionRotation(double theta_x, double theta_y) {
  return pcc::PlanarAxisRotation<double>(theta_y, -theta_x);
}

void SectionKinematics(double length, double theta_x, double theta_y, SectionTransform* out) {
  const Ad2 tx(theta_x, Eigen::Vector2d(1.0, 0.0));
  const Ad2 ty(theta_y, Eigen::Vector2d(0.0, 1.0));
  Eigen::Matrix<Ad2, 3, 3> R, Rh;
  Eigen::Matrix<Ad2, 3, 1> t;
  Ad2 chord;
  pcc::Section<Ad2>(length, tx, ty, &R, &Rh, &chord, &t);
  for (int i = 0; i < 3; ++i) {
    out->t(i) = t(i).value();
    for (int k = 0; k < 2; ++k) out->dt[k](i) = t(i).derivatives()(k);
    for (int j = 0; j < 3; ++j) {
      out->R(i, j) = R(i, j).value();
      for (int k = 0; k < 2; ++k) out->dR[k](i, j) = R(i, j).derivatives()(k);
    }
  }
}

void Kinematics(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q) {
  const int nseg = model.num_segments();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  data.frames[0] = pose;
  int f = 0, section = 0;
  for (int s = 0; s < nseg; ++s) {
    const auto& sp = model.params().segments[s];
    for (int i = 0; i < sp.sections; ++i, ++section) {
      SectionTransform& st = data.section_transforms[section];
      SectionKinematics(model.section_length(section), q(2 * section), q(2 * section + 1), &st);
      data.section_base[section] = pose;
      pose.translation() += pose.linear() * st.t;
      pose.linear() = pose.linear() * st.R;
      data.frames[++f] = pose;
    }
    pose.translation() += pose.linear() * Eigen::Vector3d(0, 0, -sp.connector_length_m);
    data.frames[++f] = pose;
  }
  data.tip = pose.translation();

  // Position Jacobian of each segment end P: column (2i + k) for section i before P is
  //   R_i (∂t_i/∂q_k + ∂R_i/∂q_k · s_i),  s_i = (R_i R_local)ᵀ (P − p_tip,i),
  // with (R_i, p_i) the world pose of section i's base.
  for (int s = 0; s < nseg; ++s) {
    Eigen::MatrixXd& J = data.segment_end_jacobians[s];
    const Eigen::Vector3d P = data.frames[data.frame_of_segment_end[s]].translation();
    const int end_section = model.first_section(s) + model.params().segments[s].sections;
    for (int i = 0; i < model.num_sections(); ++i) {
      if (i >= end_section) {
        J.middleCols<2>(2 * i).setZero();
        continue;
      }
      const SectionTransform& st = data.section_transforms[i];
      const Eigen::Isometry3d& base = data.section_base[i];
      const Eigen::Vector3d p_tip = base.translation() + base.linear() * st.t;
      const Eigen::Vector3d local = (base.linear() * st.R).transpose() * (P - p_tip);
      for (int k = 0; k < 2; ++k) {
        J.col(2 * i + k) = base.linear() * (st.dt[k] + st.dR[k] * local);
      }
    }
  }
  data.tip_jacobian = data.segment_end_jacobians.back();
}

void ArmSamplePoints(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                     std::vector<ArmPoint>* points, int per_section) {
  Kinematics(model, data, q);
  points->clear();
  int f = 0, section = 0;
  for (int s = 0; s < model.num_segments(); ++s) {
    for (int i = 0; i < model.params().segments[s].sections; ++i, ++section) {
      const Eigen::Isometry3d& base = data.frames[f++];
      for (int k = 1; k <= per_section; ++k) {
        const double frac = static_cast<double>(k) / per_section;
        SectionTransform st;
        SectionKinematics(frac * model.section_length(section), frac * q[2 * section],
                          frac * q[2 * section + 1], &st);
        points->push_back({base * st.t, model.section_radius(section)});
      }
    }
    points->push_back({data.frames[++f].translation(), model.section_radius(section - 1)});
  }
}

int ArmSamplesPerSection(const std::vector<Obstacle>& obstacles) {
  for (const auto& o : obstacles)
    if (o.shape != Obstacle::Shape::kSphere) return 8;
  return 4;
}

}  // namespace softmpc
