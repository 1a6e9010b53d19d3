// The penalised MPC's detour (beyond the paper): preview points inside an obstacle, inflated by
// the arm's radius and a margin, are moved onto the inflated sphere before the tracking cost
// sees them.
//
// Why: the paper's penalty L·exp(−l‖E − o‖²) on a reference that runs through the obstacle gives
// the MPC two local plans: stay in front of the sphere while the reference passes through it,
// or swing around it. Over a 0.47 s horizon the first wins until the reference has left the
// sphere, and then the plan jumps to the second: the tip waits, then swings 3–4 cm in a few
// control periods and overshoots (tip path 1.2–1.4× the reference's on CVODE). With the detour
// the tracking cost itself leads around the sphere, and the tip follows a smooth path.
//
// The map is a central projection: a point r inside the inflated sphere (o, R) goes to where the
// ray from q₀ through r leaves the sphere, q₀ = o + ½R·û, û the horizontal direction from the
// arm's vertical axis (through the base) out to o. Points on the sphere map to themselves and the
// map is continuous wherever r ≠ q₀, so a path entering and leaving the sphere gets a detour
// without jumps. A path through the centre passes inward of q₀ and detours on the side facing
// the arm's axis (the side that needs less bending); a path more than ½R outside the centre
// detours outside, its own side.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "controllers/controller.h"

namespace softmpc {

/// A sphere the detour goes around: centre (world, m) and inflated radius (m).
struct DetourSphere {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius_m = 0;
};

/// Moves every point of `preview` that lies inside a sphere onto it (spheres in order). Points
/// outside every sphere are left bit for bit. Allocates nothing.
void DetourAroundSpheres(const std::vector<DetourSphere>& spheres, ReferencePreview* preview);

/// One point's image under the projection of one sphere (the point itself when outside it).
Eigen::Vector3d DetourPoint(const DetourSphere& sphere, const Eigen::Vector3d& r);

}  // namespace softmpc
