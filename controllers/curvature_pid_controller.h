// Curvature PID (the lab's PID, srl-ethz/3d-soft-trunk src/Controllers/PID.cpp): per bending
// coordinate of each segment, PID on the curvature error against q_ref, the damped least
// squares IK of the reference (warm-started from the previous solution), plus the gravity and
// elastic compensation A⁺(g + K q):
//
//   e_s = mean over the segment's sections of (q_ref − q)   (one entry per θx, θy)
//   u   = k_p e + z − k_d P q̇ + A⁺(g + K q),   z ← z + k_i e T   (z: the integral, Pa)
//
// The lab ran P only (k_p = 0.2·K_u, Ziegler–Nichols' P rule, K_u = 3000, 2500 mbar/rad); I and
// D are here, off by default. Anti-windup: z does not integrate an entry whose command the
// limiter clipped in the direction the error pushes (conditional integration), and |z| ≤
// integral_limit_pa.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "controllers/ik.h"
#include "controllers/task_space.h"

namespace softmpc {

struct CurvaturePidOptions {
  TorqueCommandOptions command{1.0 / 50, 2e5};  ///< the lab's default controller rate
  /// Per segment, base first (Pa/rad on the pseudo-pressure); one value applies to all.
  Eigen::VectorXd kp_pa_per_rad = (Eigen::VectorXd(2) << 6e4, 5e4).finished();
  Eigen::VectorXd ki_pa_per_rad_s = Eigen::VectorXd::Zero(1);
  Eigen::VectorXd kd_pa_s_per_rad = Eigen::VectorXd::Zero(1);
  double integral_limit_pa = 65000;  ///< |z| bound per entry
  IkOptions ik;
  bool IsValid(std::string* why) const;
};

CurvaturePidOptions LoadCurvaturePidOptions(const YAML::Node& node, const std::string& source);

class CurvaturePidController : public TorqueController {
 public:
  CurvaturePidController(const ArmModel& model, const CurvaturePidOptions& options);
  std::string name() const override { return "curvature_pid"; }
  int preview_steps() const override { return 0; }
  const CurvaturePidOptions& options() const { return options_; }
  const Eigen::VectorXd& q_ref() const { return q_ref_; }
  /// The integral z (Pa, one per pseudo-pressure).
  const Eigen::VectorXd& integral() const { return z_; }

 protected:
  bool Law(const Observation& now, const ReferencePreview& ref, Eigen::VectorXd& tau) override;
  void ResetLaw(const Observation& first) override;
  void AfterLimit(const Eigen::VectorXd& u_law, const Eigen::VectorXd& u_applied) override;

 private:
  /// The gain of pseudo-pressure entry i (segment i / 2) from a per-segment or scalar list.
  static double Gain(const Eigen::VectorXd& g, int i) { return g.size() == 1 ? g(0) : g(i / 2); }

  CurvaturePidOptions options_;
  Eigen::MatrixXd P_;  ///< nu × nq: the segment mean of its sections' coordinates
  Eigen::VectorXd q_ref_, e_, z_, z_step_;
  Eigen::VectorXd q_error_, segment_rate_, u_;  ///< per-step buffers (nq, nu, nu)
};

}  // namespace softmpc
