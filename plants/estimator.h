// State estimator: PCC curvature q and q̇ from motion-capture frames.
//
// For segment s the relative rotation of consecutive segment-end frames,
// R_s = R_{frames[s]}ᵀ R_{frames[s+1]}, is the bending of the segment (its connector is
// straight along the local −z and does not rotate). Its rotation vector ω = log(R_s), expressed
// in the segment's base frame, is (θy, −θx, 0) of the whole segment (docs/design.md), so
// θx = −ω_y, θy = ω_x; a twist component ω_z (noise) is dropped. The logarithm goes through the
// quaternion, so it is exact at q = 0 and for large bending (θ < π).
//
// A segment of S > 1 sections has 2S curvature coordinates but one end pose, which the rotation
// alone cannot split: the fit starts from (θx, θy)/S in each section (constant curvature along
// the segment) and then moves the sections' curvatures by Levenberg-Marquardt onto
// the measured end pose relative to the segment's base, residual [Δp; L·Δω] with L the segment
// length (position in m, rotation vee(R_mᵀR − RᵀR_m)/2 weighted to metres). With S = 2 the
// pose determines the sections (4 unknowns; the twist is only second order in the curvature, so
// 5 equations count) and the fit recovers them; with more the fit reproduces the pose and the
// damping keeps it near the constant-curvature start.
//
// q̇ is a filtered finite difference: with raw_k = (q_k − q_{k−1})/Δt and a = exp(−2π f_c Δt),
// q̇_k = a q̇_{k−1} + (1 − a) raw_k; q̇ = 0 at the first measurement after Reset(). With
// `velocity: frames` q̇ is instead the unfiltered difference (q − q_prev)/Δ of the measurement's
// frames and its previous_frames (Δ its previous_interval_s), as the lab's curvature calculator
// differentiated its last two motion-capture frames.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "model/arm_data.h"
#include "model/arm_model.h"
#include "plants/options.h"
#include "plants/plant.h"

namespace softmpc {

/// Buffers of the pose fit for segments of several sections, sized for one model.
struct CurvatureFitWorkspace {
  explicit CurvatureFitWorkspace(const ArmModel& model);
  std::vector<SectionTransform> sections;       ///< of the segment being fitted
  std::vector<Eigen::Isometry3d> section_base;  ///< in the segment's base frame
  Eigen::MatrixXd J, H;
  Eigen::VectorXd r, g, step, trial;
  Eigen::LDLT<Eigen::MatrixXd> ldlt;
};

/// q (model.nq()) from segment-end frames (model.num_segments() + 1 of them, base first).
/// Without a workspace one is made for the call (allocates).
void CurvatureFromFrames(const ArmModel& model, const std::vector<Eigen::Isometry3d>& frames,
                         Eigen::Ref<Eigen::VectorXd> q, CurvatureFitWorkspace* workspace = nullptr);

class StateEstimator {
 public:
  /// Throws std::invalid_argument if !options.IsValid().
  StateEstimator(const ArmModel& model, const EstimatorOptions& options = {});

  void Reset();
  /// Updates q and q̇ from a measurement; a measurement not newer than the last one only
  /// refreshes q (no derivative step). A measurement with a non-finite frame is rejected (q and
  /// q̇ stay; returns false). Throws std::invalid_argument on a wrong frame count, and with
  /// `velocity: frames` on a measurement without previous frames (or a non-positive interval).
  bool Update(const Measurement& m);

  const Eigen::VectorXd& q() const { return q_; }
  const Eigen::VectorXd& dq() const { return dq_; }
  bool initialized() const { return initialized_; }

 private:
  ArmModel model_;
  EstimatorOptions options_;
  CurvatureFitWorkspace fit_;
  Eigen::VectorXd q_, dq_, q_prev_, q_frames_before_;
  double t_prev_ = 0;
  bool initialized_ = false;
};

}  // namespace softmpc
