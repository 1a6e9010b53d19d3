// The last line of defence between any controller and the valves (docs/design.md
// "Conventions"): the applied pseudo-pressures are finite, inside every segment's hexagon (so
// the chamber pressures are in [0, p_max]), inside an optional box |u| ≤ box, and within
// |u − u_prev| ≤ Δu_max per entry of the previously applied command.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <vector>

#include "controllers/controller.h"

#include "model/actuation.h"
#include "model/arm_model.h"

namespace softmpc {

class CommandLimiter {
 public:
  /// How a candidate outside a segment's hexagon is brought in: kLine, back along the line
  /// from u_prev; kRadial, scaled towards 0 (its direction kept, as the lab's pseudo2real
  /// clamped each segment's pseudo-pressure norm), then along the line if that left the rate
  /// box. kLine stops at the boundary where the line leaves it: a candidate that stays outside
  /// holds the command there, where kRadial slides it along the boundary.
  enum class Saturation { kLine, kRadial };

  /// box_pa ≤ 0 or +inf: no box. du_max_pa: +inf for no rate limit.
  CommandLimiter(const ArmModel& model, double du_max_pa, double box_pa,
                 Saturation saturation = Saturation::kLine);

  /// Moves a candidate u (in/out) into the admissible set: non-finite entries are replaced by
  /// u_prev's, then the rate box around u_prev and the box, then into each hexagon as
  /// `saturation` says. u_prev must be admissible (ProjectAdmissible). Returns true if u
  /// changed.
  bool Apply(const Eigen::Ref<const Eigen::VectorXd>& u_prev, Eigen::Ref<Eigen::VectorXd> u) const;
  /// Finite, inside box and hexagon (scaling towards 0), ignoring the rate limit.
  bool ProjectAdmissible(Eigen::Ref<Eigen::VectorXd> u) const;
  /// True if u is finite, inside box and hexagons (to a relative 1e-9), and within the rate
  /// limit of u_prev (to 1e-9 Pa).
  bool Admissible(const Eigen::Ref<const Eigen::VectorXd>& u_prev,
                  const Eigen::Ref<const Eigen::VectorXd>& u) const;
  /// The command a controller starts from: the pseudo-pressures of the measured chamber
  /// pressures (clamped to [0, p_max]; zero if they are missing or not finite), made admissible.
  void FromMeasured(const Eigen::VectorXd& chamber_pressures, Eigen::VectorXd& u) const;
  /// Chamber pressures of an admissible u (PseudoToChamber).
  void ToChambers(const Eigen::Ref<const Eigen::VectorXd>& u, Eigen::Ref<Eigen::VectorXd> p) const;

  double du_max() const { return du_max_; }
  double box() const { return box_; }

 private:
  ArmModel model_;
  double du_max_, box_;
  Saturation saturation_;
  std::vector<Hexagon> hexagons_;
};

/// The end of a controller step: the limited candidate u becomes the previous command and the
/// command (its chamber pressures through the limiter), and the time since t0 the step's solve
/// and solver time.
void FinishStep(const CommandLimiter& limiter, const Eigen::VectorXd& u, Eigen::VectorXd& u_prev,
                Command& command, ControllerStats& stats,
                std::chrono::steady_clock::time_point t0);

}  // namespace softmpc
