// Actuation maps between chamber pressures p (3 per segment, each in [0, p_max]) and the two
// bidirectional pseudo-pressures per segment u_s = C_s p_s (docs/design.md).
//
// The reachable set {C_s p : 0 ≤ p ≤ p_max} of one segment is a zonotope with three
// generators, a hexagon; ActuationPolytope gives it exactly as H u ≤ h.
#pragma once

#include <Eigen/Core>

#include "model/arm_model.h"

namespace softmpc {

/// Exact reachable pseudo-pressures of one segment: H (6×2) u_s ≤ h (6).
struct Hexagon {
  Eigen::Matrix<double, 6, 2> H;
  Eigen::Matrix<double, 6, 1> h;
};
Hexagon SegmentHexagon(const Eigen::Matrix<double, 2, 3>& C, double p_max);

/// Block-diagonal H (6·nseg × nu) and h of every segment's hexagon.
void ActuationPolytope(const ArmModel& model, Eigen::MatrixXd* H, Eigen::VectorXd* h);

/// Largest facet ratio max_k (H u_s)_k / h_k over segments: ≤ 1 inside the hexagons.
double HexagonLoad(const ArmModel& model, const Eigen::Ref<const Eigen::VectorXd>& u);

/// Pseudo-pressures to chamber pressures: per segment the minimum-norm solution of C_s p = u_s,
/// shifted along the null space of C_s until its smallest entry is 0 (a common offset does not
/// bend), then clamped to [0, p_max]. A u_s outside its hexagon is first scaled towards 0 onto
/// the hexagon's boundary (its bending direction kept). Returns true if any segment saturated.
/// Non-finite entries of u are treated as 0 and count as saturation.
bool PseudoToChamber(const ArmModel& model, const Eigen::Ref<const Eigen::VectorXd>& u,
                     Eigen::Ref<Eigen::VectorXd> p);

/// Chamber pressures to pseudo-pressures: u_s = C_s p_s.
void ChamberToPseudo(const ArmModel& model, const Eigen::Ref<const Eigen::VectorXd>& p,
                     Eigen::Ref<Eigen::VectorXd> u);

/// Scales u in place onto the hexagons (per segment, towards 0); returns true if it changed.
bool SaturateToHexagon(const ArmModel& model, Eigen::Ref<Eigen::VectorXd> u);

}  // namespace softmpc
