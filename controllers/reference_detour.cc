#include "controllers/reference_detour.h"

#include <cmath>

namespace softmpc {

Eigen::Vector3d DetourPoint(const DetourSphere& sphere, const Eigen::Vector3d& r) {
  const Eigen::Vector3d& o = sphere.center;
  const double R = sphere.radius_m;
  if (!(R > 0) || !((r - o).squaredNorm() < R * R)) return r;
  // û: horizontal, from the vertical axis through the base out to the centre.
  Eigen::Vector3d u(o.x(), o.y(), 0.0);
  if (u.norm() < 1e-12) u = Eigen::Vector3d::UnitX();
  u.normalize();
  const Eigen::Vector3d w = 0.5 * R * u;  // q₀ − o
  Eigen::Vector3d d = r - (o + w);
  if (d.norm() < 1e-12 * R) d = -u;  // r at q₀ itself: towards the axis
  d.normalize();
  // |w + s d| = R, s > 0 (|w| < R: one positive root).
  const double b = w.dot(d);
  const double s = -b + std::sqrt(b * b + R * R - w.squaredNorm());
  return o + w + s * d;
}

void DetourAroundSpheres(const std::vector<DetourSphere>& spheres, ReferencePreview* preview) {
  for (auto& r : preview->points)
    for (const auto& sphere : spheres) r = DetourPoint(sphere, r);
}

}  // namespace softmpc
