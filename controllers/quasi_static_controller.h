// Quasi-static baseline (paper section "Simulation"): no dynamics, two modes.
//
// closed_loop (default; the paper's and the lab's controller: "inverse kinematics … and small
// iterative updates to reduce the error"): each step the measured task-space error
// e = r_0 − tip_meas (Observation::tip; the forward kinematics of the estimated q where no tip
// is measured) is integrated into an offset, o ← o + feedback_gain·e (‖o‖ ≤ max_offset_m:
// anti-windup when the target is out of reach), and the feedforward step below is taken for the
// target r_0 + o. An integral controller in task space: a constant model error leaves no steady
// bias.
//
// feedforward (open loop): damped least squares IK of r_0 (warm-started from the previous IK
// solution), the static pseudo-pressure u* = u_s(q*) moved into the hexagons, approached in
// small steps: u ← u_prev + clamp(gain·(u* − u_prev), ±Δu_max). A model error stays as a bias.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "controllers/command_limiter.h"
#include "controllers/controller.h"
#include "controllers/ik.h"
#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/statics.h"

namespace softmpc {

struct QuasiStaticOptions {
  std::string mode = "closed_loop";  ///< closed_loop | feedforward
  double period_s = 1.0 / 15.0;
  double du_max_pa = 3000.0;   ///< per entry per step (Pa)
  double gain = 0.5;           ///< feedforward: fraction of the remaining pressure error per step
  double feedback_gain = 0.2;  ///< closed_loop: fraction of the tip error integrated per step
  double max_offset_m = 0.05;  ///< closed_loop: bound on the integrated task-space offset (m)
  IkOptions ik;
  bool IsValid(std::string* why) const;
};

/// Defaults, then the keys of `node` (strict; ConfigError names `source`).
QuasiStaticOptions LoadQuasiStaticOptions(const YAML::Node& node, const std::string& source);

class QuasiStaticController : public Controller {
 public:
  QuasiStaticController(const ArmModel& model, const QuasiStaticOptions& options);
  void Reset(const Observation& first) override;
  const Command& Compute(const Observation& now, const ReferencePreview& ref) override;
  const ControllerStats& stats() const override { return stats_; }
  double period() const override { return options_.period_s; }
  int horizon() const override { return 0; }
  std::string name() const override { return "quasi_static"; }
  /// The static pressure target of the last step (inside the hexagons).
  const Eigen::VectorXd& target_pressure() const { return u_star_; }
  /// The IK solution of the last target (r_0, closed_loop: r_0 + offset).
  const Eigen::VectorXd& ik_solution() const { return q_ik_; }
  /// closed_loop: the integrated task-space offset o (m).
  const Eigen::Vector3d& offset() const { return offset_; }

 private:
  /// IK of target (warm-started), its static pressure in the hexagons, approached by `gain`.
  bool StaticStep(const Eigen::Vector3d& target);
  bool ClosedLoopStep(const Observation& now, const ReferencePreview& ref);

  ArmModel model_;
  QuasiStaticOptions options_;
  ArmData data_;
  StaticsWorkspace statics_;  ///< the static-pressure solve's operator and buffers
  CommandLimiter limiter_;
  Eigen::VectorXd q_ik_, u_star_, u_prev_, u_cand_;
  Eigen::Vector3d offset_ = Eigen::Vector3d::Zero();
  Command command_;
  ControllerStats stats_;
};

}  // namespace softmpc
