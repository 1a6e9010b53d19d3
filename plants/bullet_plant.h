// BulletPlant: a double-precision Bullet btMultiBody of short rigid links — the
// "higher-fidelity" plant whose bending is not constant curvature unless the loads make it so.
//
// Discretisation of segment s (length L, n = links_per_segment, h = L/n): n spherical joints at
// arc positions (k − ½)h, k = 1..n, so each rigid link between two joints carries the
// orientation of the arc at its midpoint (midpoint rule: the tip position error is O(θ/n²)).
// Bodies, base first (every body's frame: origin at its centre of mass, its axis along the local
// −z, its length from its joint to its far end):
//   per segment: a fixed half-link (h/2) at the segment base, then n bodies on spherical joints
//   (lengths h, …, h, h/2), then the connector (fixed joint). Mass is spread uniformly along
//   the arc (h/2-links carry half of m_s/n), so the total mass equals the arm's; each body's
//   inertia is a solid cylinder of its mass, length and local radius.
// Joint loads, applied as joint torques each substep (Bullet's joints have none):
//   spring  τ = −(n k_s ω_x, n k_s ω_y, r_t n k_s ω_z), ω = log of the joint rotation;
//   damper  −(n d_s, n d_s, r_d n d_s)·ω̇, integrated implicitly, (M + h D) v⁺ = M v, with the
//           chain's mass matrix M (the dampers of short links are far too stiff for an explicit
//           step); r_t, r_d the twist ratios of the options;
//   pressure moment (F_y, −F_x, 0) at every joint of the segment, F = a_s C_s p (so that under a
//           uniform moment the segment bends as the PCC segment: k_s θ = a_s C_s p).
// Gravity −z, a fixed internal substep, linear/angular body damping 0, velocity caps lifted,
// sleeping disabled. Links collide (capsules of the local radius) with the obstacles only.
//
// PlantState.values: per bending joint (segment-major) its quaternion (x, y, z, w), then per
// bending joint its angular velocity (3, child frame), then the tip force (3, N), then the
// Actuator and Sensor states.
// Contact warm-starting caches are not part of the state: a restore continues exactly as the
// original run while no contact is active.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "model/arm_model.h"
#include "plants/options.h"
#include "plants/plant_core.h"

namespace softmpc {

class BulletPlant final : public PlantCore {
 public:
  static constexpr const char* kName = "bullet";

  /// `controller_arm` is the controller's model; the plant's own arm follows options.mismatch.
  /// Throws std::invalid_argument / ConfigError on invalid options. Starts at rest, straight,
  /// with zero pressures. The tip force (SetTipForce) acts at the end of the last connector.
  BulletPlant(const ArmModel& controller_arm, const BulletPlantOptions& options = {});
  ~BulletPlant() override;

  /// Contacts during the last Step(): one per (link, obstacle), its deepest point over the
  /// substeps. `link` is the body index of the layout above.
  const std::vector<Contact>& contacts() const override { return contacts_; }

  const BulletPlantOptions& options() const { return options_; }
  int num_links() const;
  double total_mass() const;
  /// Rotation vectors ω (child-in-parent, rad) of the bending joints of a segment, base first.
  std::vector<Eigen::Vector3d> JointRotations(int segment) const;
  /// World frames of all bodies (origin at the body's centre of mass).
  std::vector<Eigen::Isometry3d> LinkFrames() const;
  /// Radius and length of a body (its capsule).
  double link_radius(int link) const;
  double link_length(int link) const;

 private:
  struct Impl;
  // Construction, in this order.
  void BuildLayout();
  void BuildWorld();
  void BuildMultiBody();
  void AddColliders();
  void AddObstacles();
  void SetUpDamping();
  // The own state: the bending joints' quaternions, then their angular velocities.
  int OwnStateSize() const override;
  std::vector<double> OwnState() const override;
  std::vector<double> OwnRestState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                   const Eigen::Ref<const Eigen::VectorXd>& p) const override;
  void RestoreOwnState(const Eigen::VectorXd& own, const Eigen::Vector3d& tip_force) override;
  // A step: equal substeps, each loads, Bullet's step, implicit damping, contacts.
  StepStatus Advance(double dt) override;
  void ApplyJointTorques(const Eigen::VectorXd& pressure);
  void UpdateDampingFactor(double h);
  void ApplyDamping();
  void CollectContacts();
  // The measured frames: the far ends of the connectors.
  void MeasureTruth(Measurement* truth) override;
  void SegmentEndFrames(std::vector<Eigen::Isometry3d>* frames) const;

  BulletPlantOptions options_;
  std::unique_ptr<Impl> impl_;
  Eigen::VectorXd force_u_, p_mid_;
  std::vector<Contact> contacts_;
};

}  // namespace softmpc
