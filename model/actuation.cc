#include "model/actuation.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>

namespace softmpc {

Hexagon SegmentHexagon(const Eigen::Matrix<double, 2, 3>& C, double p_max) {
  // The zonotope {C p : p ∈ [0, p_max]³} has one pair of facets normal to each generator c_j;
  // the support along a normal n is p_max · Σ_k max(0, n·c_k).
  Hexagon hex;
  for (int j = 0; j < 3; ++j) {
    Eigen::Vector2d n(-C(1, j), C(0, j));
    n.normalize();
    for (int sign = 0; sign < 2; ++sign) {
      const Eigen::Vector2d nn = sign == 0 ? n : Eigen::Vector2d(-n);
      double support = 0;
      for (int k = 0; k < 3; ++k) support += std::max(0.0, nn.dot(C.col(k)));
      hex.H.row(2 * j + sign) = nn.transpose();
      hex.h(2 * j + sign) = p_max * support;
    }
  }
  return hex;
}

void ActuationPolytope(const ArmModel& model, Eigen::MatrixXd* H, Eigen::VectorXd* h) {
  const int nseg = model.num_segments();
  H->setZero(6 * nseg, model.nu());
  h->setZero(6 * nseg);
  for (int s = 0; s < nseg; ++s) {
    const Hexagon hex = SegmentHexagon(model.params().segments[s].chamber_directions, model.p_max());
    H->block<6, 2>(6 * s, 2 * s) = hex.H;
    h->segment<6>(6 * s) = hex.h;
  }
}

namespace {

double SegmentLoad(const Hexagon& hex, const Eigen::Vector2d& u) {
  return ((hex.H * u).array() / hex.h.array()).maxCoeff();
}

}  // namespace

double HexagonLoad(const ArmModel& model, const Eigen::Ref<const Eigen::VectorXd>& u) {
  double load = 0;
  for (int s = 0; s < model.num_segments(); ++s) {
    const Hexagon hex = SegmentHexagon(model.params().segments[s].chamber_directions, model.p_max());
    load = std::max(load, SegmentLoad(hex, u.segment<2>(2 * s)));
  }
  return load;
}

bool SaturateToHexagon(const ArmModel& model, Eigen::Ref<Eigen::VectorXd> u) {
  bool changed = false;
  for (int s = 0; s < model.num_segments(); ++s) {
    Eigen::Vector2d us = u.segment<2>(2 * s);
    if (!us.allFinite()) {
      us.setZero();
      changed = true;
    }
    const Hexagon hex = SegmentHexagon(model.params().segments[s].chamber_directions, model.p_max());
    const double load = SegmentLoad(hex, us);
    if (load > 1.0) {
      us /= load;
      changed = true;
    }
    u.segment<2>(2 * s) = us;
  }
  return changed;
}

bool PseudoToChamber(const ArmModel& model, const Eigen::Ref<const Eigen::VectorXd>& u,
                     Eigen::Ref<Eigen::VectorXd> p) {
  bool saturated = false;
  const double p_max = model.p_max();
  for (int s = 0; s < model.num_segments(); ++s) {
    const Eigen::Matrix<double, 2, 3>& C = model.params().segments[s].chamber_directions;
    Eigen::Vector2d us = u.segment<2>(2 * s);
    if (!us.allFinite()) {
      us.setZero();
      saturated = true;
    }
    const Hexagon hex = SegmentHexagon(C, p_max);
    const double load = SegmentLoad(hex, us);
    if (load > 1.0) {
      us /= load;
      saturated = true;
    }
    // Minimum-norm solution Cᵀ(CCᵀ)⁻¹u, then the smallest shift along the positive null
    // vector n (C n = 0) that makes every chamber non-negative.
    const Eigen::Matrix2d CCt = C * C.transpose();
    Eigen::Vector3d ps = C.transpose() * CCt.ldlt().solve(us);
    Eigen::Vector3d n = Eigen::Vector3d(C.row(0).transpose()).cross(Eigen::Vector3d(C.row(1).transpose()));
    if (n.sum() < 0) n = -n;
    const double shift = ((-ps).array() / n.array()).maxCoeff();
    ps += shift * n;
    p.segment<3>(3 * s) = ps.cwiseMax(0.0).cwiseMin(p_max);
  }
  return saturated;
}

void ChamberToPseudo(const ArmModel& model, const Eigen::Ref<const Eigen::VectorXd>& p,
                     Eigen::Ref<Eigen::VectorXd> u) {
  for (int s = 0; s < model.num_segments(); ++s) {
    u.segment<2>(2 * s) = model.params().segments[s].chamber_directions * p.segment<3>(3 * s);
  }
}

}  // namespace softmpc
