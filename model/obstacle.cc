#include "model/obstacle.h"

#include "common/checks.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace softmpc {
namespace {

constexpr double kMaxDistance_m = 10;  // beyond it an obstacle is a typo, not a workspace

// Signed distance from the centred rectangle |x| ≤ a, |y| ≤ b of the point (x, y), with its
// gradient in (x, y).
double RectangleDistance(double x, double y, double a, double b, double* gx, double* gy) {
  const double qx = std::abs(x) - a, qy = std::abs(y) - b;
  const double sx = x < 0 ? -1.0 : 1.0, sy = y < 0 ? -1.0 : 1.0;
  if (qx > 0 || qy > 0) {
    const double ox = std::max(qx, 0.0), oy = std::max(qy, 0.0);
    const double d = std::hypot(ox, oy);
    *gx = sx * ox / d;
    *gy = sy * oy / d;
    return d;
  }
  if (qx > qy) {
    *gx = sx;
    *gy = 0;
    return qx;
  }
  *gx = 0;
  *gy = sy;
  return qy;
}

// A solid of revolution about z through c with the cross-section |ρ − rho0| ≤ a, |z| ≤ b.
double RevolvedDistance(const Eigen::Vector3d& d, double rho0, double a, double b,
                        Eigen::Vector3d* gradient) {
  const double rho = std::hypot(d.x(), d.y());
  double g_rho = 0, g_z = 0;
  const double value = RectangleDistance(rho - rho0, d.z(), a, b, &g_rho, &g_z);
  if (gradient) {
    // On the axis the radial direction is any: take x.
    const Eigen::Vector2d radial =
        rho > 0 ? Eigen::Vector2d(d.x() / rho, d.y() / rho) : Eigen::Vector2d(1, 0);
    *gradient << g_rho * radial, g_z;
  }
  return value;
}

double BoxDistance(const Eigen::Vector3d& d, const Eigen::Vector3d& h, Eigen::Vector3d* gradient) {
  const Eigen::Vector3d q = d.cwiseAbs() - h;
  const Eigen::Vector3d sign = d.unaryExpr([](double v) { return v < 0 ? -1.0 : 1.0; });
  const Eigen::Vector3d out = q.cwiseMax(0.0);
  const double outside = out.norm();
  if (outside > 0) {
    if (gradient) *gradient = sign.cwiseProduct(out) / outside;
    return outside;
  }
  Eigen::Index axis = 0;
  const double inside = q.maxCoeff(&axis);
  if (gradient) *gradient = sign[axis] * Eigen::Vector3d::Unit(axis);
  return inside;
}

// Half-extents of the obstacle's axis-aligned bounding box.
Eigen::Vector3d BoundingHalfExtents(const Obstacle& o) {
  switch (o.shape) {
    case Obstacle::Shape::kSphere:
      return Eigen::Vector3d::Constant(o.radius_m);
    case Obstacle::Shape::kBox:
      return o.half_extents_m;
    case Obstacle::Shape::kCylinder:
    case Obstacle::Shape::kPlateWithHole:
      return Eigen::Vector3d(o.radius_m, o.radius_m, o.half_height_m);
  }
  return Eigen::Vector3d::Zero();
}

}  // namespace

bool Obstacle::IsValid(std::string* why) const {
  if (!center.allFinite()) return Fail(why, "centre_m must be finite");
  if (center.cwiseAbs().maxCoeff() > kMaxDistance_m) return Fail(why, "centre_m must be within 10 m");
  if (radius_m > kMaxDistance_m || half_height_m > kMaxDistance_m ||
      hole_radius_m > kMaxDistance_m || (half_extents_m.array() > kMaxDistance_m).any())
    return Fail(why, "obstacle dimensions must be ≤ 10 m");
  switch (shape) {
    case Shape::kSphere:
      if (!FinitePositive(radius_m)) return Fail(why, "radius_m must be > 0");
      break;
    case Shape::kBox:
      if (!half_extents_m.allFinite() || (half_extents_m.array() <= 0).any())
        return Fail(why, "half_extents_m must be > 0");
      break;
    case Shape::kCylinder:
      if (!FinitePositive(radius_m)) return Fail(why, "radius_m must be > 0");
      if (!FinitePositive(half_height_m)) return Fail(why, "half_height_m must be > 0");
      break;
    case Shape::kPlateWithHole:
      if (!FinitePositive(hole_radius_m)) return Fail(why, "hole_radius_m must be > 0");
      if (!(radius_m > hole_radius_m)) return Fail(why, "radius_m must be > hole_radius_m");
      if (!FinitePositive(half_height_m)) return Fail(why, "half_height_m must be > 0");
      break;
  }
  return true;
}

Obstacle MakeSphere(const Eigen::Vector3d& c, double r) {
  Obstacle o;
  o.center = c;
  o.radius_m = r;
  return o;
}

const char* ObstacleShapeName(Obstacle::Shape shape) {
  switch (shape) {
    case Obstacle::Shape::kSphere:
      return "sphere";
    case Obstacle::Shape::kBox:
      return "box";
    case Obstacle::Shape::kCylinder:
      return "cylinder";
    case Obstacle::Shape::kPlateWithHole:
      return "plate_with_hole";
  }
  return "?";
}

bool ObstacleShapeFromName(const std::string& name, Obstacle::Shape* shape) {
  for (Obstacle::Shape s : {Obstacle::Shape::kSphere, Obstacle::Shape::kBox,
                            Obstacle::Shape::kCylinder, Obstacle::Shape::kPlateWithHole}) {
    if (name == ObstacleShapeName(s)) {
      *shape = s;
      return true;
    }
  }
  return false;
}

double SignedDistance(const Obstacle& o, const Eigen::Vector3d& p, Eigen::Vector3d* gradient) {
  const Eigen::Vector3d d = p - o.center;
  switch (o.shape) {
    case Obstacle::Shape::kSphere: {
      const double n = d.norm();
      if (gradient) *gradient = n > 0 ? Eigen::Vector3d(d / n) : Eigen::Vector3d::UnitZ();
      return n - o.radius_m;
    }
    case Obstacle::Shape::kBox:
      return BoxDistance(d, o.half_extents_m, gradient);
    case Obstacle::Shape::kCylinder:
      return RevolvedDistance(d, 0.0, o.radius_m, o.half_height_m, gradient);
    case Obstacle::Shape::kPlateWithHole: {
      const double half_width = (o.radius_m - o.hole_radius_m) / 2;
      return RevolvedDistance(d, o.hole_radius_m + half_width, half_width, o.half_height_m,
                              gradient);
    }
  }
  return std::numeric_limits<double>::infinity();
}

double SignedDistance(const std::vector<Obstacle>& obstacles, const Eigen::Vector3d& p) {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& o : obstacles) d = std::min(d, SignedDistance(o, p));
  return d;
}

std::vector<std::vector<Eigen::Vector3d>> ObstacleOutlines(const Obstacle& o, int a, int b, int n) {
  const double pi = 3.14159265358979323846;
  auto circle = [&](double r) {
    std::vector<Eigen::Vector3d> line;
    for (int j = 0; j <= n; ++j) {
      Eigen::Vector3d p = o.center;
      p[a] += r * std::cos(2 * pi * j / n);
      p[b] += r * std::sin(2 * pi * j / n);
      line.push_back(p);
    }
    return line;
  };
  // The rectangle lo ≤ (p[a], p[b]) − centre ≤ hi.
  auto rectangle = [&](double lo_a, double hi_a, double lo_b, double hi_b) {
    std::vector<Eigen::Vector3d> line;
    for (const auto& [u, v] : {std::pair{lo_a, lo_b}, {hi_a, lo_b}, {hi_a, hi_b}, {lo_a, hi_b}, {lo_a, lo_b}}) {
      Eigen::Vector3d p = o.center;
      p[a] += u;
      p[b] += v;
      line.push_back(p);
    }
    return line;
  };
  const bool along_z = a != 2 && b != 2;  // the plane is horizontal: cylinders look round
  // The extent along axis c of a solid of revolution about z: its radius across, h along z.
  auto extent = [&](int c, double r, double h) { return c == 2 ? h : r; };
  switch (o.shape) {
    case Obstacle::Shape::kSphere:
      return {circle(o.radius_m)};
    case Obstacle::Shape::kBox:
      return {rectangle(-o.half_extents_m[a], o.half_extents_m[a], -o.half_extents_m[b],
                        o.half_extents_m[b])};
    case Obstacle::Shape::kCylinder: {
      if (along_z) return {circle(o.radius_m)};
      const double ea = extent(a, o.radius_m, o.half_height_m);
      const double eb = extent(b, o.radius_m, o.half_height_m);
      return {rectangle(-ea, ea, -eb, eb)};
    }
    case Obstacle::Shape::kPlateWithHole: {
      if (along_z) return {circle(o.radius_m), circle(o.hole_radius_m)};
      // One axis is z (h), the other horizontal (the rim from the hole out, on both sides).
      const double h = o.half_height_m, r0 = o.hole_radius_m, r1 = o.radius_m;
      if (a == 2) return {rectangle(-h, h, r0, r1), rectangle(-h, h, -r1, -r0)};
      return {rectangle(r0, r1, -h, h), rectangle(-r1, -r0, -h, h)};
    }
  }
  return {};
}

std::vector<Obstacle> SphereCover(const Obstacle& o, double radius) {
  if (o.shape == Obstacle::Shape::kSphere) return {o};
  // Cells of side s have circumradius s·√3/2 = radius: a sphere at the centre of a cell that
  // meets the solid (its centre within the circumradius of it) contains the cell.
  const double side = 2 * radius / std::sqrt(3.0);
  const Eigen::Vector3d half = BoundingHalfExtents(o);
  Eigen::Vector3i cells;
  for (int a = 0; a < 3; ++a) cells[a] = std::max(1, static_cast<int>(std::ceil(2 * half[a] / side)));
  std::vector<Obstacle> out;
  for (int i = 0; i < cells.x(); ++i)
    for (int j = 0; j < cells.y(); ++j)
      for (int k = 0; k < cells.z(); ++k) {
        const Eigen::Vector3d f((i + 0.5) / cells.x(), (j + 0.5) / cells.y(), (k + 0.5) / cells.z());
        const Eigen::Vector3d cell_half = (2 * half).cwiseQuotient(cells.cast<double>()) / 2;
        const Eigen::Vector3d c = o.center - half + 2 * half.cwiseProduct(f);
        if (SignedDistance(o, c) > cell_half.norm()) continue;
        Obstacle s;
        s.center = c;
        s.radius_m = cell_half.norm();
        out.push_back(s);
      }
  return out;
}

}  // namespace softmpc
