// Obstacles of the arm's workspace as solids with a signed distance: the one description that
// the plants (Bullet collides with them), the controllers (the joint-set finder, the penalised
// MPC) and the metrics (whole-arm clearance) read. World frame, metres.
//
// Shapes (the cylinder's and the plate's axis is world z):
//   sphere           centre, radius_m
//   box              centre, half_extents_m (axis-aligned)
//   cylinder         centre, radius_m, half_height_m
//   plate_with_hole  centre, radius_m (outer), hole_radius_m, half_height_m (half the
//                    thickness): an annular disc, the "narrow hole" the arm passes through.
// The cylinder and the plate are solids of revolution about z, so their distance is the 2-D
// distance to their rectangular cross-section in (ρ, z): exact, as is the sphere's and the
// box's.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace softmpc {

struct Obstacle {
  enum class Shape { kSphere, kBox, kCylinder, kPlateWithHole };
  Shape shape = Shape::kSphere;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius_m = 0;                                       ///< sphere, cylinder, plate (outer)
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Zero();  ///< box
  double half_height_m = 0;                                  ///< cylinder, plate (along world z)
  double hole_radius_m = 0;                                  ///< plate: the hole's radius
  /// Finite, positive dimensions within 10 m; a plate's hole smaller than the plate.
  bool IsValid(std::string* why) const;
};

/// A sphere of radius r (m) at c (world, m).
Obstacle MakeSphere(const Eigen::Vector3d& c, double r);

/// "sphere", "box", "cylinder", "plate_with_hole" (the YAML spelling).
const char* ObstacleShapeName(Obstacle::Shape shape);
/// The shape of a YAML name; false if there is none.
bool ObstacleShapeFromName(const std::string& name, Obstacle::Shape* shape);

/// Signed distance of p from the obstacle's surface (m): > 0 outside, < 0 inside. With
/// `gradient`, its gradient (a unit vector where the distance is differentiable; on a ridge one
/// of the one-sided gradients; at a sphere's centre an arbitrary unit vector).
double SignedDistance(const Obstacle& obstacle, const Eigen::Vector3d& p,
                      Eigen::Vector3d* gradient = nullptr);

/// Smallest signed distance of p from any of the obstacles (+∞ for none).
double SignedDistance(const std::vector<Obstacle>& obstacles, const Eigen::Vector3d& p);

/// The obstacle's section through its centre in the plane of world axes a and b (0 x, 1 y, 2 z),
/// as closed polylines (first point repeated last; circles with n segments): one for a sphere,
/// a box, a cylinder, the outer rim and then the hole for a plate seen along z, and the plate's
/// two halves in a vertical plane. For plots.
std::vector<std::vector<Eigen::Vector3d>> ObstacleOutlines(const Obstacle& obstacle, int a, int b,
                                                           int n = 48);

/// Spheres of radius `radius` whose union contains the obstacle: a sphere is itself; any other
/// shape gets one sphere per cell of a cubic grid of circumradius `radius` that meets the solid.
/// The union stays within 2·radius of the solid. For controllers that only know spheres
/// (obstacle_mpc's penalty and detour).
std::vector<Obstacle> SphereCover(const Obstacle& obstacle, double radius);

}  // namespace softmpc
