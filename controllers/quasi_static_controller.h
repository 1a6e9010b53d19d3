// Quasi-static baseline (paper section "Simulation"): no dynamics. Each step, damped least
// squares IK of the current reference r_0 (warm-started from the previous IK solution), the
// static pseudo-pressure u* = A⁺(K q* + g(q*)) (model StaticPseudoPressure) moved into the
// hexagons, then approached in small steps: u ← u_prev + clamp(gain·(u* − u_prev), ±Δu_max).
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "controllers/command_limiter.h"
#include "controllers/controller.h"
#include "controllers/ik.h"
#include "model/arm_data.h"
#include "model/arm_model.h"

namespace softmpc {

struct QuasiStaticOptions {
  double period_s = 1.0 / 15.0;
  double du_max_pa = 3000.0;   ///< per entry per step (Pa)
  double gain = 0.5;           ///< fraction of the remaining pressure error applied per step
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
  /// The static target of the last step.
  const Eigen::VectorXd& target_pressure() const { return u_star_; }
  const Eigen::VectorXd& ik_solution() const { return q_ik_; }

 private:
  ArmModel model_;
  QuasiStaticOptions options_;
  ArmData data_;
  CommandLimiter limiter_;
  Eigen::VectorXd q_ik_, u_star_, u_prev_, u_cand_;
  Command command_;
  ControllerStats stats_;
};

}  // namespace softmpc
