// Obstacle distances against brute force: a voxel grid classified by each shape's defining
// inequalities (not by the distance code), whose boundary voxels give the distance to the
// surface to within a voxel.
#include "model/obstacle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace softmpc {
namespace {

// The solid by its definition.
bool Inside(const Obstacle& o, const Eigen::Vector3d& p) {
  const Eigen::Vector3d d = p - o.center;
  const double rho = std::hypot(d.x(), d.y());
  switch (o.shape) {
    case Obstacle::Shape::kSphere:
      return d.norm() <= o.radius_m;
    case Obstacle::Shape::kBox:
      return (d.cwiseAbs().array() <= o.half_extents_m.array()).all();
    case Obstacle::Shape::kCylinder:
      return rho <= o.radius_m && std::abs(d.z()) <= o.half_height_m;
    case Obstacle::Shape::kPlateWithHole:
      return rho >= o.hole_radius_m && rho <= o.radius_m && std::abs(d.z()) <= o.half_height_m;
  }
  return false;
}

std::vector<Obstacle> Shapes() {
  std::vector<Obstacle> out(4);
  out[0].shape = Obstacle::Shape::kSphere;
  out[0].center = {0.01, -0.02, -0.2};
  out[0].radius_m = 0.02;
  out[1].shape = Obstacle::Shape::kBox;
  out[1].center = {-0.01, 0.0, -0.25};
  out[1].half_extents_m = {0.03, 0.01, 0.02};
  out[2].shape = Obstacle::Shape::kCylinder;
  out[2].center = {0.0, 0.02, -0.1};
  out[2].radius_m = 0.015;
  out[2].half_height_m = 0.025;
  out[3].shape = Obstacle::Shape::kPlateWithHole;
  out[3].center = {0.0, 0.0, -0.135};
  out[3].radius_m = 0.04;
  out[3].hole_radius_m = 0.02;
  out[3].half_height_m = 0.006;
  return out;
}

constexpr double kVoxel = 0.001;  // m
constexpr double kHalfSpan = 0.06;  // the grid: the obstacle's centre ± this, per axis

// Centres of the voxels inside the solid with a neighbour outside (the solid's skin) and of
// those outside with a neighbour inside.
std::vector<Eigen::Vector3d> Boundary(const Obstacle& o) {
  const int n = static_cast<int>(2 * kHalfSpan / kVoxel);
  auto at = [&](int i, int j, int k) {
    return Eigen::Vector3d(o.center + Eigen::Vector3d(i, j, k) * kVoxel -
                           Eigen::Vector3d::Constant(kHalfSpan));
  };
  std::vector<char> in(static_cast<std::size_t>(n) * n * n);
  auto idx = [&](int i, int j, int k) { return (static_cast<std::size_t>(i) * n + j) * n + k; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) in[idx(i, j, k)] = Inside(o, at(i, j, k));
  std::vector<Eigen::Vector3d> out;
  for (int i = 1; i + 1 < n; ++i)
    for (int j = 1; j + 1 < n; ++j)
      for (int k = 1; k + 1 < n; ++k) {
        const char c = in[idx(i, j, k)];
        if (c != in[idx(i + 1, j, k)] || c != in[idx(i - 1, j, k)] || c != in[idx(i, j + 1, k)] ||
            c != in[idx(i, j - 1, k)] || c != in[idx(i, j, k + 1)] || c != in[idx(i, j, k - 1)])
          out.push_back(at(i, j, k));
      }
  return out;
}

TEST(Obstacle, SignedDistanceAgreesWithAVoxelGridOfTheSolid) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.045, 0.045);
  for (const Obstacle& o : Shapes()) {
    std::string why;
    ASSERT_TRUE(o.IsValid(&why)) << why;
    const std::vector<Eigen::Vector3d> skin = Boundary(o);
    ASSERT_GT(skin.size(), 100u);
    int inside = 0;
    for (int t = 0; t < 300; ++t) {
      const Eigen::Vector3d p = o.center + Eigen::Vector3d(u(rng), u(rng), u(rng));
      double brute = 1e9;
      for (const auto& s : skin) brute = std::min(brute, (p - s).norm());
      const bool in = Inside(o, p);
      inside += in;
      const double d = SignedDistance(o, p);
      EXPECT_EQ(d <= 0, in) << ObstacleShapeName(o.shape) << " at " << p.transpose();
      // The skin voxels straddle the surface: within a voxel diagonal of it.
      EXPECT_NEAR(std::abs(d), brute, std::sqrt(3.0) * kVoxel)
          << ObstacleShapeName(o.shape) << " at " << p.transpose();
    }
    EXPECT_GT(inside, 5) << ObstacleShapeName(o.shape);  // both signs were checked
  }
}

TEST(Obstacle, GradientIsAUnitVectorAndMatchesFiniteDifferences) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  for (const Obstacle& o : Shapes()) {
    int checked = 0;
    for (int t = 0; t < 400; ++t) {
      const Eigen::Vector3d p = o.center + Eigen::Vector3d(u(rng), u(rng), u(rng));
      Eigen::Vector3d g;
      SignedDistance(o, p, &g);
      EXPECT_NEAR(g.norm(), 1.0, 1e-12);
      // Central differences at two steps; where they disagree p is near a ridge (inside a box,
      // on the medial surface): no derivative to compare.
      Eigen::Vector3d fd1, fd2;
      for (int a = 0; a < 3; ++a) {
        const Eigen::Vector3d e = Eigen::Vector3d::Unit(a);
        fd1[a] = (SignedDistance(o, p + 1e-6 * e) - SignedDistance(o, p - 1e-6 * e)) / 2e-6;
        fd2[a] = (SignedDistance(o, p + 1e-5 * e) - SignedDistance(o, p - 1e-5 * e)) / 2e-5;
      }
      if ((fd1 - fd2).norm() > 1e-6) continue;
      ++checked;
      EXPECT_LT((g - fd1).norm(), 1e-6) << ObstacleShapeName(o.shape) << " at " << p.transpose();
    }
    EXPECT_GT(checked, 300) << ObstacleShapeName(o.shape);
  }
}

TEST(Obstacle, SphereCoverContainsTheSolidAndStaysNearIt) {
  const double r = 0.008;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  for (const Obstacle& o : Shapes()) {
    const std::vector<Obstacle> cover = SphereCover(o, r);
    ASSERT_FALSE(cover.empty());
    for (const Obstacle& s : cover) {
      EXPECT_EQ(s.shape, Obstacle::Shape::kSphere);
      if (o.shape != Obstacle::Shape::kSphere) {
        EXPECT_LE(s.radius_m, r + 1e-15);  // else itself
      }
      EXPECT_LE(SignedDistance(o, s.center), s.radius_m);  // it meets the solid
    }
    int covered = 0;
    for (int t = 0; t < 20000; ++t) {
      const Eigen::Vector3d p = o.center + Eigen::Vector3d(u(rng), u(rng), u(rng));
      if (!Inside(o, p)) continue;
      bool in_a_sphere = false;
      for (const Obstacle& s : cover) in_a_sphere = in_a_sphere || (p - s.center).norm() <= s.radius_m;
      EXPECT_TRUE(in_a_sphere) << ObstacleShapeName(o.shape) << " at " << p.transpose();
      ++covered;
    }
    EXPECT_GT(covered, 50) << ObstacleShapeName(o.shape);
  }
}

TEST(Obstacle, IsValidNamesTheKeyAndShapesReadBackByName) {
  Obstacle plate = Shapes()[3];
  std::string why;
  plate.hole_radius_m = plate.radius_m;
  EXPECT_FALSE(plate.IsValid(&why));
  EXPECT_NE(why.find("hole_radius_m"), std::string::npos) << why;
  Obstacle box = Shapes()[1];
  box.half_extents_m.y() = 0;
  EXPECT_FALSE(box.IsValid(&why));
  EXPECT_NE(why.find("half_extents_m"), std::string::npos) << why;
  for (const Obstacle& o : Shapes()) {
    Obstacle::Shape back = Obstacle::Shape::kSphere;
    ASSERT_TRUE(ObstacleShapeFromName(ObstacleShapeName(o.shape), &back));
    EXPECT_EQ(back, o.shape);
  }
  Obstacle::Shape none;
  EXPECT_FALSE(ObstacleShapeFromName("torus", &none));
}

}  // namespace
}  // namespace softmpc
