#include "experiments/reference.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace softmpc {

const char* ReferenceTypeName(ReferenceType type) {
  switch (type) {
    case ReferenceType::kCircle:
      return "circle";
    case ReferenceType::kSquare:
      return "square";
    case ReferenceType::kFigure8:
      return "figure8";
    case ReferenceType::kSteps:
      return "steps";
    case ReferenceType::kHold:
      return "hold";
  }
  return "?";
}

Reference::Reference(ReferenceSpec spec) : spec_(std::move(spec)) {}

double Reference::Phase(double t) const {
  if (spec_.period_s <= 0) return 0;
  const double laps = (t - spec_.start_s) / spec_.period_s;
  return std::clamp(laps, 0.0, spec_.turns);
}

double Reference::EndTime() const {
  switch (spec_.type) {
    case ReferenceType::kCircle:
    case ReferenceType::kSquare:
    case ReferenceType::kFigure8:
      return spec_.start_s + spec_.turns * spec_.period_s;
    case ReferenceType::kSteps:
      return spec_.start_s + spec_.hold_s * static_cast<double>(spec_.points.size());
    case ReferenceType::kHold:
      return spec_.start_s;
  }
  return 0;
}

namespace {

// Point of the square perimeter at fraction s ∈ [0, 1) of a lap, counter-clockwise, starting at
// the middle of the +x edge. Local 2-D coordinates (centre at the origin).
Eigen::Vector2d SquarePoint(double a, double s) {
  const double h = a / 2;
  double d = (s - std::floor(s)) * 4 * a;  // distance travelled from the start
  // Walk: up the +x edge (h from the middle to the corner), then the other edges.
  const Eigen::Vector2d corners[4] = {{h, h}, {-h, h}, {-h, -h}, {h, -h}};
  const Eigen::Vector2d dirs[4] = {{0, 1}, {-1, 0}, {0, -1}, {1, 0}};
  Eigen::Vector2d p(h, 0);
  // first half edge
  if (d <= h) return p + d * dirs[0];
  d -= h;
  p = corners[0];
  for (int e = 1; e < 4; ++e) {
    if (d <= a) return p + d * dirs[e];
    d -= a;
    p = corners[e];
  }
  return p + d * dirs[0];  // last half edge back to the start
}

}  // namespace

Eigen::Vector3d Reference::At(double t) const {
  const ReferenceSpec& s = spec_;
  const double sign = s.clockwise ? -1.0 : 1.0;
  switch (s.type) {
    case ReferenceType::kCircle: {
      const double phi =
          s.start_angle_deg * std::numbers::pi / 180 + sign * 2 * std::numbers::pi * Phase(t);
      return s.centre_m +
             Eigen::Vector3d(s.radius_m * std::cos(phi), s.radius_m * std::sin(phi), 0);
    }
    case ReferenceType::kSquare: {
      Eigen::Vector2d p = SquarePoint(s.side_m, Phase(t));
      const double laps = Phase(t);
      if (laps >= s.turns && std::fabs(laps - std::round(laps)) < 1e-12) p = {s.side_m / 2, 0};
      return s.centre_m + Eigen::Vector3d(p.x(), sign * p.y(), 0);
    }
    case ReferenceType::kFigure8: {
      const double phi = 2 * std::numbers::pi * Phase(t);
      return s.centre_m + Eigen::Vector3d(s.width_m / 2 * std::sin(phi),
                                          sign * s.height_m / 2 * std::sin(2 * phi), 0);
    }
    case ReferenceType::kSteps: {
      if (s.points.empty()) return Eigen::Vector3d::Zero();
      if (t < s.start_s) return s.points.front();
      const auto i = static_cast<std::size_t>(std::floor((t - s.start_s) / s.hold_s));
      return s.points[std::min(i, s.points.size() - 1)];
    }
    case ReferenceType::kHold:
      return s.point;
  }
  return Eigen::Vector3d::Zero();
}

std::vector<CornerPassage> Reference::Corners() const {
  std::vector<CornerPassage> out;
  if (spec_.type != ReferenceType::kSquare || spec_.period_s <= 0) return out;
  const double h = spec_.side_m / 2;
  const double sign = spec_.clockwise ? -1.0 : 1.0;
  const Eigen::Vector2d corners[4] = {{h, h}, {-h, h}, {-h, -h}, {h, -h}};
  const Eigen::Vector2d dirs[4] = {{0, 1}, {-1, 0}, {0, -1}, {1, 0}};  // edge e leaves corner e-1
  const double edge_time = spec_.period_s / 4;
  // Corner c (0..3) is reached after (c + 0.5) edges of a lap.
  for (int lap = 0; lap < static_cast<int>(std::ceil(spec_.turns)); ++lap) {
    for (int c = 0; c < 4; ++c) {
      const double laps = lap + (c + 0.5) / 4;
      if (laps > spec_.turns + 1e-12) break;
      CornerPassage p;
      p.point = spec_.centre_m + Eigen::Vector3d(corners[c].x(), sign * corners[c].y(), 0);
      p.incoming = Eigen::Vector3d(dirs[c].x(), sign * dirs[c].y(), 0);
      p.outgoing = Eigen::Vector3d(dirs[(c + 1) % 4].x(), sign * dirs[(c + 1) % 4].y(), 0);
      p.time_s = spec_.start_s + laps * spec_.period_s;
      p.edge_time_s = edge_time;
      out.push_back(p);
    }
  }
  return out;
}

}  // namespace softmpc
