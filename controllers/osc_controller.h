// Operational-space control at the tip (the lab's OSC, Fischer et al. 2022, "Dynamic task space
// control enables soft manipulators to perform real-world tasks"; srl-ethz/3d-soft-trunk
// src/Controllers/OSC.cpp), on this model:
//
//   ẍ_d = r̈ + k_p e + k_d (ṙ − J q̇) + Σ field,  e = r − x saturated at error_saturation_m
//   Λ   = (J B⁻¹ Jᵀ)⁻¹                              (damped where J B⁻¹ Jᵀ is near singular)
//   τ   = Jᵀ Λ ẍ_d + (I − Jᵀ J̄ᵀ) τ_null + g + K q,  τ_null = −k_null q̇
//
// then u = A⁺ τ through TorqueController's limiter. x is the measured tip (the forward
// kinematics where none is measured), ṙ and r̈ come from the preview (task_space.h). J̄ is the
// lab's damped pseudo-inverse of J (null_space: kinematic) or the dynamically consistent
// B⁻¹ Jᵀ Λ (null_space: dynamic), whose null-space torque leaves the tip acceleration unchanged.
// Like the lab's law it compensates neither c(q, q̇), D q̇ nor J̇ q̇: the PD law holds exactly at
// q̇ = 0 (tests/controllers/lab_controllers_test.cc).
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

#include "controllers/task_space.h"

namespace softmpc {

struct OscOptions {
  TorqueCommandOptions command{1.0 / 80, 2e5};  ///< the lab ran OSC at 80 Hz
  double kp_per_s2 = 170;           ///< k_p (s⁻²): the lab's
  double kd_per_s = 5.5;            ///< k_d (s⁻¹): the lab's
  double error_saturation_m = 0.05; ///< ‖e‖ cap in the P term (the lab's 5 cm); 0: none
  double k_null_nms = 5.5e-4;       ///< k_null (N·m·s/rad): the lab's k_d·1e-4
  std::string null_space = "kinematic";  ///< kinematic (the lab's) | dynamic
  double pinv_threshold = 0.05;     ///< J̄: singular-value threshold (m/rad), the lab's
  double pinv_damping = 0.1;        ///< J̄: damping (m/rad), the lab's
  /// Λ: the same damped rule on the eigenvalues of J B⁻¹ Jᵀ (1/kg). Not the lab's (it adds
  /// 0.02·(i+1) to J's columns when J is near singular); threshold and damping below the
  /// smallest eigenvalue the circle's configurations reach.
  double inertia_threshold_per_kg = 1.0;
  double inertia_damping_per_kg = 1.0;
  PotentialFieldOptions potential_field;
  std::vector<FieldSphere> obstacles;  ///< spheres the potential field pushes the tip from
  bool IsValid(std::string* why) const;
};

/// Defaults, then the keys of `node` (strict; ConfigError names `source`).
OscOptions LoadOscOptions(const YAML::Node& node, const std::string& source);

class OscController : public TorqueController {
 public:
  OscController(const ArmModel& model, const OscOptions& options);
  std::string name() const override { return "osc"; }
  const OscOptions& options() const { return options_; }
  /// Replaces the potential field's spheres.
  void set_obstacles(const std::vector<FieldSphere>& spheres) { options_.obstacles = spheres; }
  /// ẍ_d and Λ of the last step.
  const Eigen::Vector3d& desired_acceleration() const { return ddx_d_; }
  const Eigen::Matrix3d& task_inertia() const { return lambda_; }

 protected:
  bool Law(const Observation& now, const ReferencePreview& ref, Eigen::VectorXd& tau) override;

 private:
  OscOptions options_;
  Eigen::MatrixXd J_, binv_jt_, jbar_, null_;
  Eigen::Matrix3d m_, lambda_;
  Eigen::Vector3d tip_velocity_ = Eigen::Vector3d::Zero();
  Eigen::LLT<Eigen::MatrixXd> llt_;
  DampedPseudoInverseSolver pinv_;
  Eigen::Vector3d ddx_d_ = Eigen::Vector3d::Zero();
};

/// Reads a potential_field map and an obstacles {centres_m, radii_m | radius_m} map into o.
void ReadPotentialField(StrictReader& r, PotentialFieldOptions* field,
                        std::vector<FieldSphere>* spheres);

}  // namespace softmpc
