#include "controllers/command_limiter.h"

#include <cmath>
#include <limits>

namespace softmpc {
namespace {
// Target a hexagon shrunk by this relative margin, so round-off never puts u outside.
constexpr double kShrink = 1.0 - 1e-9;
}  // namespace

CommandLimiter::CommandLimiter(const ArmModel& model, double du_max_pa, double box_pa,
                               Saturation saturation)
    : model_(model),
      du_max_(du_max_pa > 0 ? du_max_pa : std::numeric_limits<double>::infinity()),
      box_(box_pa > 0 ? box_pa : std::numeric_limits<double>::infinity()),
      saturation_(saturation) {
  for (int s = 0; s < model.num_segments(); ++s)
    hexagons_.push_back(SegmentHexagon(model.params().segments[s].chamber_directions, model.p_max()));
}

void CommandLimiter::FromMeasured(const Eigen::VectorXd& chamber_pressures,
                                  Eigen::VectorXd& u) const {
  u.setZero(model_.nu());
  if (chamber_pressures.size() == model_.num_chambers() && chamber_pressures.allFinite()) {
    const Eigen::VectorXd p = chamber_pressures.cwiseMax(0.0).cwiseMin(model_.p_max());
    ChamberToPseudo(model_, p, u);
  }
  ProjectAdmissible(u);
}

bool CommandLimiter::ProjectAdmissible(Eigen::Ref<Eigen::VectorXd> u) const {
  bool changed = false;
  for (int i = 0; i < u.size(); ++i) {
    if (!std::isfinite(u[i])) {
      u[i] = 0;
      changed = true;
    }
    const double c = std::clamp(u[i], -box_, box_);
    if (c != u[i]) changed = true;
    u[i] = c;
  }
  for (std::size_t s = 0; s < hexagons_.size(); ++s) {
    Eigen::Vector2d us = u.segment<2>(2 * s);
    double load = 0;
    for (int f = 0; f < 6; ++f) load = std::max(load, hexagons_[s].H.row(f).dot(us) / hexagons_[s].h[f]);
    if (load > kShrink) {
      u.segment<2>(2 * s) = us * (kShrink / load);
      changed = true;
    }
  }
  return changed;
}

bool CommandLimiter::Apply(const Eigen::Ref<const Eigen::VectorXd>& u_prev,
                           Eigen::Ref<Eigen::VectorXd> u) const {
  bool changed = false;
  for (int i = 0; i < u.size(); ++i) {
    double v = std::isfinite(u[i]) ? u[i] : u_prev[i];
    v = std::clamp(v, u_prev[i] - du_max_, u_prev[i] + du_max_);
    v = std::clamp(v, -box_, box_);
    if (v != u[i]) changed = true;
    u[i] = v;
  }
  // Radial: towards 0 until inside the hexagon (the box keeps holding: every entry shrinks),
  // kept if it stays in the rate box; else, and always with kLine, back along u_prev → u until
  // inside each hexagon (the rate box and the box are convex and contain both ends, so the
  // whole segment stays inside them).
  for (std::size_t s = 0; s < hexagons_.size(); ++s) {
    if (saturation_ == Saturation::kRadial) {
      const Eigen::Vector2d us = u.segment<2>(2 * s);
      double load = 0;
      for (int f = 0; f < 6; ++f)
        load = std::max(load, hexagons_[s].H.row(f).dot(us) / hexagons_[s].h[f]);
      if (load <= kShrink) continue;
      const Eigen::Vector2d scaled = us * (kShrink / load);
      if ((scaled - u_prev.segment<2>(2 * s)).cwiseAbs().maxCoeff() <= du_max_) {
        u.segment<2>(2 * s) = scaled;
        changed = true;
        continue;
      }
    }
    const Eigen::Vector2d a = u_prev.segment<2>(2 * s);
    const Eigen::Vector2d d = u.segment<2>(2 * s) - a;
    double t = 1.0;
    for (int f = 0; f < 6; ++f) {
      const double hd = hexagons_[s].H.row(f).dot(d);
      if (hd <= 0) continue;
      const double slack = kShrink * hexagons_[s].h[f] - hexagons_[s].H.row(f).dot(a);
      t = std::min(t, std::max(0.0, slack / hd));
    }
    if (t < 1.0) {
      u.segment<2>(2 * s) = a + t * d;
      changed = true;
    }
  }
  return changed;
}

bool CommandLimiter::Admissible(const Eigen::Ref<const Eigen::VectorXd>& u_prev,
                                const Eigen::Ref<const Eigen::VectorXd>& u) const {
  if (!u.allFinite()) return false;
  for (int i = 0; i < u.size(); ++i) {
    if (std::abs(u[i] - u_prev[i]) > du_max_ + 1e-9) return false;
    if (std::abs(u[i]) > box_ * (1 + 1e-9)) return false;
  }
  for (std::size_t s = 0; s < hexagons_.size(); ++s) {
    const Eigen::Vector2d us = u.segment<2>(2 * s);
    for (int f = 0; f < 6; ++f)
      if (hexagons_[s].H.row(f).dot(us) > hexagons_[s].h[f] * (1 + 1e-9)) return false;
  }
  return true;
}

void CommandLimiter::ToChambers(const Eigen::Ref<const Eigen::VectorXd>& u,
                                Eigen::Ref<Eigen::VectorXd> p) const {
  PseudoToChamber(model_, u, p);
}

void FinishStep(const CommandLimiter& limiter, const Eigen::VectorXd& u, Eigen::VectorXd& u_prev,
                Command& command, ControllerStats& stats,
                std::chrono::steady_clock::time_point t0) {
  u_prev = u;
  command.pseudo_pressures = u;
  limiter.ToChambers(u, command.chamber_pressures);
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  stats.solve_time_s = dt;
  stats.solver_time_s = dt;
}

}  // namespace softmpc
