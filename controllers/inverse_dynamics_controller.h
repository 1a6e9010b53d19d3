// Inverse-dynamics task-space control (the lab's IDCon, srl-ethz/3d-soft-trunk
// src/Controllers/IDCon.cpp, after Nakanishi et al. 2008), on this model:
//
//   ẍ_d   = r̈ + k_p e + k_d (ṙ − J q̇),  e = r − x (saturated at error_saturation_m if > 0)
//   q̈_ref = J̄ (ẍ_d − J̇ q̇) + (I − J̄ J)(−k_null q̇)
//   τ     = B q̈_ref + c + D q̇ + g + K q
//
// J̄ the damped pseudo-inverse (task_space.h; the lab's threshold 0.1, damping 0.05), J̇ q̇ by a
// central difference of J along q̇ (the lab: J's backward difference in time). The lab's τ is
// B q̈_ref + g + K q; c + D q̇ are added so that with an exact model q̈ = q̈_ref
// (tests/controllers/lab_controllers_test.cc), the law the name promises.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "controllers/task_space.h"

namespace softmpc {

struct InverseDynamicsOptions {
  TorqueCommandOptions command{1.0 / 50, 2e5};  ///< the lab ran it at 50 Hz
  double kp_per_s2 = 70;            ///< k_p (s⁻²): the lab's
  double kd_per_s = 5.5;            ///< k_d (s⁻¹): the lab's
  double k_null_per_s = 5.5;        ///< null-space damping (s⁻¹): the lab's (its k_d)
  double error_saturation_m = 0;    ///< 0: none (the lab's)
  double pinv_threshold = 0.1;      ///< m/rad, the lab's
  double pinv_damping = 0.05;       ///< m/rad, the lab's
  bool IsValid(std::string* why) const;
};

InverseDynamicsOptions LoadInverseDynamicsOptions(const YAML::Node& node, const std::string& source);

class InverseDynamicsController : public TorqueController {
 public:
  InverseDynamicsController(const ArmModel& model, const InverseDynamicsOptions& options);
  std::string name() const override { return "inverse_dynamics"; }
  const InverseDynamicsOptions& options() const { return options_; }
  /// q̈_ref and ẍ_d of the last step.
  const Eigen::VectorXd& ddq_ref() const { return ddq_ref_; }
  const Eigen::Vector3d& desired_acceleration() const { return ddx_d_; }

 protected:
  bool Law(const Observation& now, const ReferencePreview& ref, Eigen::VectorXd& tau) override;

 private:
  InverseDynamicsOptions options_;
  Eigen::MatrixXd J_, jbar_, null_;
  Eigen::VectorXd ddq_ref_, scratch_q_;
  Eigen::Vector3d ddx_d_ = Eigen::Vector3d::Zero(), tip_velocity_ = Eigen::Vector3d::Zero();
  DampedPseudoInverseSolver pinv_;
};

}  // namespace softmpc
