// Mutable workspace of an ArmModel: every buffer the hot functions write, sized once by
// ArmModel::MakeData(). Nothing in Kinematics() or Dynamics() allocates.
#pragma once

#include <Eigen/Core>
#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "model/arm_model.h"

namespace KDL {
class ChainDynParam;
class JntArray;
class JntSpaceInertiaMatrix;
}  // namespace KDL

namespace softmpc {

/// Local transform of one PCC section: tip rotation R and tip position t in the section's
/// base frame, and their partial derivatives along θx (index 0) and θy (index 1).
struct SectionTransform {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  Eigen::Matrix3d dR[2];
  Eigen::Vector3d dt[2];
};

class ArmData {
 public:
  ArmData(ArmData&&) noexcept;
  ArmData& operator=(ArmData&&) noexcept;
  ~ArmData();

  // ---- Kinematics() ----
  /// World poses along the arm, base to tip. Index table:
  ///   frames[0]                 base (identity)
  ///   then per segment s: one frame per section end (its sections in order), then the
  ///   connector end (the segment end frame; equal to the last section end if the
  ///   connector length is zero).
  /// frame_of_segment_end[s] indexes frames; the last one is the tip frame.
  std::vector<Eigen::Isometry3d> frames;
  std::vector<int> frame_of_segment_end;
  /// E(q): tip position (world, m) = frames[frame_of_segment_end.back()].translation().
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();
  /// ∂E/∂q (3×nq).
  Eigen::MatrixXd tip_jacobian;
  /// Position Jacobian of every segment end frame (3×nq each); the last equals tip_jacobian.
  std::vector<Eigen::MatrixXd> segment_end_jacobians;

  // ---- Dynamics() ----
  Eigen::VectorXd q, dq;     ///< the state of the last Dynamics() call
  Eigen::VectorXd xi;        ///< linkage joints ξ = m(q) (nxi)
  Eigen::VectorXd dxi;       ///< ξ̇ = J_m q̇
  Eigen::MatrixXd Jm;        ///< ∂m/∂q (nxi×nq), block-diagonal per section
  Eigen::VectorXd Jm_dot_dq; ///< J̇_m q̇ = ∂²m/∂q²[q̇, q̇]
  Eigen::MatrixXd B_xi;      ///< linkage mass matrix (nxi×nxi)
  Eigen::VectorXd c_xi;      ///< linkage Coriolis/centrifugal force C_ξ(ξ, ξ̇) ξ̇
  Eigen::VectorXd g_xi;      ///< linkage gravity force
  Eigen::MatrixXd B;         ///< B(q) = J_mᵀ B_ξ J_m (nq×nq)
  Eigen::VectorXd c;         ///< c(q, q̇) = J_mᵀ (B_ξ J̇_m q̇ + c_ξ)
  Eigen::VectorXd g;         ///< g(q) = J_mᵀ g_ξ = ∂V/∂q

  /// Per section: its local transform and the world pose of its base frame.
  std::vector<SectionTransform> section_transforms;
  std::vector<Eigen::Isometry3d> section_base;

  // ---- scratch (internal) ----
  struct Kdl;
  std::unique_ptr<Kdl> kdl;
  Eigen::MatrixXd scratch_xi_q;  ///< B_ξ J_m
  Eigen::VectorXd scratch_xi;    ///< B_ξ J̇_m q̇ + c_ξ
  Eigen::VectorXd rhs;           ///< forward dynamics right-hand side
  Eigen::LLT<Eigen::MatrixXd> llt_B;

 private:
  friend class ArmModel;
  ArmData();
};

}  // namespace softmpc
