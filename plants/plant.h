// What a controller drives. A plant is built once from its options; its mutable state is
// explicit (state() / Reset()), so a run can be checkpointed, restored and reproduced.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace softmpc {

/// What a motion-capture system and the pressure sensors give.
struct Measurement {
  double time_s = 0;
  /// World poses (z up, base at the origin): frames[0] the base, frames[s + 1] the end of
  /// segment s (after its connector); the last is the tip frame.
  std::vector<Eigen::Isometry3d> frames;
  /// The motion-capture frames taken previous_interval_s before these, where the sensor gives
  /// them (the twin with measurement.velocity_interval_s > 0); empty otherwise. An estimator with
  /// `velocity: frames` differentiates q between the two.
  std::vector<Eigen::Isometry3d> previous_frames;
  double previous_interval_s = 0;
  /// Measured chamber pressures (Pa), 3 per segment.
  Eigen::VectorXd chamber_pressures;
  /// Ground truth curvature state where the plant has one (CvodePlant); size 0 otherwise.
  /// For logs and tests only: controllers get q from the estimator.
  Eigen::VectorXd q_true, dq_true;
};

/// The tip frame's position (world, m), NaN when the measurement has no frames.
inline Eigen::Vector3d MeasuredTip(const Measurement& m) {
  return m.frames.empty() ? Eigen::Vector3d(Eigen::Vector3d::Constant(NAN))
                          : Eigen::Vector3d(m.frames.back().translation());
}

/// Full mutable state of a plant, opaque to the caller; restoring it with Reset() continues
/// exactly as the original run. The layout is the plant's own (documented there).
struct PlantState {
  std::string plant;  ///< which plant type wrote it
  double time_s = 0;
  Eigen::VectorXd values;
};

enum class StepStatus { kOk, kIntegratorFailure, kCommandRejected };
const char* ToString(StepStatus status);

/// A contact between an arm link and an obstacle (BulletPlant).
struct Contact {
  int link = -1;       ///< link index along the arm, base first
  int obstacle = -1;   ///< obstacle index in the options
  double depth_m = 0;  ///< penetration depth, ≥ 0
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
};

class Plant {
 public:
  virtual ~Plant() = default;
  /// Restores a state returned by state() (or made by RestState()).
  virtual void Reset(const PlantState& initial) = 0;
  /// The state at rest in curvature q (per section of the plant's arm model) with chamber
  /// pressures p (Pa); q̇ = 0 and the valve delay lines filled with p.
  virtual PlantState RestState(
      const Eigen::Ref<const Eigen::VectorXd>& q,
      const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures) const = 0;
  /// The state in curvature q moving at q̇ with chamber pressures p (Pa), the valves' delay lines
  /// filled with `held_command` (commanded for ever before t = 0): where an open-loop replay of
  /// a log starts a window. A plant that cannot start moving throws std::invalid_argument for
  /// q̇ ≠ 0 (the default: only RestState's states).
  virtual PlantState MovingState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                 const Eigen::Ref<const Eigen::VectorXd>& dq,
                                 const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures,
                                 const Eigen::Ref<const Eigen::VectorXd>& held_command) const {
    if (!dq.isZero(0.0) || held_command != chamber_pressures)
      throw std::invalid_argument(name() + ": cannot start moving or with other pressures than commanded");
    return RestState(q, chamber_pressures);
  }
  /// Advances by dt (s) holding the commanded chamber pressures (Pa, 3 per segment). Commands
  /// are clamped to [0, p_max]; a non-finite command is rejected (status kCommandRejected,
  /// the previous command held), never passed into the physics.
  virtual StepStatus Step(double dt,
                          const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures) = 0;
  virtual const Measurement& Measure() = 0;
  virtual PlantState state() const = 0;
  virtual double time() const = 0;
  virtual int num_segments() const = 0;
  /// Contacts of the last step (empty for plants without collision geometry).
  virtual const std::vector<Contact>& contacts() const = 0;
  virtual std::string name() const = 0;
  /// External force on the tip (the origin of the last frame; world frame, N), held until
  /// changed, for disturbance tests: its generalised force is J_tipᵀ f. Returns false (and does
  /// nothing) on a plant without this input.
  virtual bool SetTipForce(const Eigen::Vector3d& /*force_n*/) { return false; }
};

}  // namespace softmpc
