// Exact PCC forward kinematics (docs/design.md "Model").
//
// A section of length L with curvature (θx, θy) has rotation vector ω = (θy, −θx, 0),
// θ = |ω|; its tip frame is R = exp([ω]×) relative to its base frame and its tip lies at
// R_half·(0, 0, −ℓ), R_half = exp(½[ω]×), chord ℓ = 2L sin(θ/2)/θ. Every function of θ is
// evaluated through θ² with a series near 0, so values and derivatives are smooth and exact at
// the straight configuration.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/obstacle.h"

namespace softmpc {

/// Fills data.frames, data.tip, data.tip_jacobian and data.segment_end_jacobians at q (nq).
void Kinematics(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q);

/// Local transform of one PCC section and its derivatives (see SectionTransform).
void SectionKinematics(double length, double theta_x, double theta_y, SectionTransform* out);

/// Rotation of the whole section, exp([ω]×) with ω = (θy, −θx, 0), without derivatives.
Eigen::Matrix3d SectionRotation(double theta_x, double theta_y);

/// A point on the arm's centreline (world, m) and the arm's radius there (m).
struct ArmPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double radius_m = 0;
};

/// The whole arm at q as points: every section at per_section equal fractions of its length
/// (the PCC arc of f·L at f·θ from the section's base frame, f = 1/n, ..., 1) with its radius,
/// and each connector end with the radius of the section before it. Calls Kinematics
/// (data.frames are q's afterwards); the clearance of the arm from an obstacle is
/// min SignedDistance(x) − ρ over these points.
void ArmSamplePoints(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                     std::vector<ArmPoint>* points, int per_section = 4);

/// The points per section that resolve these obstacles: quarters (3 cm on SoPrA, less than the
/// arm's diameter) for spheres; eighths when a thin solid (a plate, a box, a cylinder) may pass
/// between two quarter points.
int ArmSamplesPerSection(const std::vector<Obstacle>& obstacles);

}  // namespace softmpc
