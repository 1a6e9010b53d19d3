// Augmented rigid body dynamics (docs/design.md "Model"): B(q), c(q, q̇), g(q) of the PCC arm from
// its exactly-matching rigid linkage ξ = m(q), whose B_ξ, c_ξ, g_ξ come from Orocos KDL.
//
//   B(q) = J_mᵀ B_ξ J_m,   c(q, q̇) = J_mᵀ (B_ξ J̇_m q̇ + c_ξ(ξ, J_m q̇)),   g(q) = J_mᵀ g_ξ
//
// Equation of motion: A u + J_tipᵀ f = B q̈ + c + g + K q + D q̇.
#pragma once

#include <Eigen/Core>

#include "model/arm_data.h"
#include "model/arm_model.h"

namespace softmpc {

/// Fills data.xi, dxi, Jm, Jm_dot_dq, B_xi, c_xi, g_xi, B, c and g at (q, q̇). Allocates nothing.
void Dynamics(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
              const Eigen::Ref<const Eigen::VectorXd>& dq);

/// Only g(q) (and data.xi, Jm, g_xi on the way): what Dynamics() computes for g, bit for bit,
/// without B and c (KDL's mass matrix and Coriolis passes). For derivatives of g by differences.
void GravityTorque(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q);

/// Kinematics() then Dynamics(): the full model update.
void UpdateModel(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                 const Eigen::Ref<const Eigen::VectorXd>& dq);

/// The linkage joints of one section and their first and second derivatives:
/// xi[k] = m_k(θx, θy), dxi[k][j] = ∂m_k/∂q_j, ddxi[k] (2×2) = ∂²m_k/∂q².
struct SectionMap {
  double xi[8];
  double dxi[8][2];
  Eigen::Matrix2d ddxi[8];
};
void SectionLinkageMap(double length, double theta_x, double theta_y, SectionMap* out);

/// Generalised accelerations q̈ = B⁻¹(A u + τ_ext − c − g − K q − D q̇), using data from the last
/// Dynamics() call; tau_ext may be empty (size 0).
void ForwardDynamics(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                     const Eigen::Ref<const Eigen::VectorXd>& dq,
                     const Eigen::Ref<const Eigen::VectorXd>& u,
                     const Eigen::Ref<const Eigen::VectorXd>& tau_ext, Eigen::Ref<Eigen::VectorXd> ddq);

/// Energies at (q, q̇) from the last Dynamics() call: kinetic ½q̇ᵀBq̇, elastic ½qᵀKq, and the
/// gravitational potential of the point masses as docs/design.md places them (zero at the base).
struct Energy {
  double kinetic = 0, elastic = 0, gravity = 0;
  double total() const { return kinetic + elastic + gravity; }
};
Energy ComputeEnergy(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                     const Eigen::Ref<const Eigen::VectorXd>& dq);

/// Gravitational potential of the point masses (section masses at chord midpoints, connector
/// masses at their midpoints), computed from PCC kinematics alone (independent of KDL).
double GravityPotential(const ArmModel& model, const Eigen::Ref<const Eigen::VectorXd>& q);

}  // namespace softmpc
