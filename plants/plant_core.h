// PlantCore: what every plant of the arm shares, so a plant says only what is its own physics.
//
// The core holds the plant's own arm (the controller's, changed by the mismatch options), the
// valves (Actuator), the sensor, the clock, the sanitized command and the external tip force,
// and implements the Plant interface on them: Step() checks dt and sanitizes the command before
// the plant advances its physics; Measure() samples the truth the plant writes when the sensor
// is due; state(), RestState() and Reset() write and read the plant's own values followed by
// the shared tail (plants/plant_state_codec.h).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/arm_model.h"
#include "plants/actuator.h"
#include "plants/options.h"
#include "plants/plant.h"
#include "plants/sensor.h"

namespace softmpc {

class PlantCore : public Plant {
 public:
  // A plant owns its integrator or physics world: not copyable.
  PlantCore(const PlantCore&) = delete;
  PlantCore& operator=(const PlantCore&) = delete;

  void Reset(const PlantState& initial) final;
  PlantState RestState(const Eigen::Ref<const Eigen::VectorXd>& q,
                       const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures) const final;
  StepStatus Step(double dt, const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures) final;
  const Measurement& Measure() final;
  PlantState state() const final;
  PlantState MovingState(const Eigen::Ref<const Eigen::VectorXd>& q,
                         const Eigen::Ref<const Eigen::VectorXd>& dq,
                         const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures,
                         const Eigen::Ref<const Eigen::VectorXd>& held_command) const final;
  double time() const final { return time_; }
  int num_segments() const final { return model_.num_segments(); }
  /// None: a plant with collision geometry overrides it.
  const std::vector<Contact>& contacts() const override { return no_contacts_; }
  std::string name() const final { return name_; }
  bool SetTipForce(const Eigen::Vector3d& force_n) final {
    tip_force_ = force_n;
    return true;
  }
  const Eigen::Vector3d& tip_force() const { return tip_force_; }
  /// The plant's own (possibly mismatched) arm.
  const ArmModel& model() const { return model_; }

 protected:
  /// `class_name` prefixes the messages of the exceptions; `name` is the plant type (name(),
  /// PlantState.plant). The plant's arm is `controller_arm` changed by `mismatch`, its valves
  /// the arm's with the `valves` overrides; `has_truth`: the plant measures its true q, q̇
  /// (Measurement.q_true, dq_true).
  PlantCore(const char* class_name, const char* name, const ArmModel& controller_arm,
            const MismatchOptions& mismatch, const ValveOptions& valves,
            const SensorOptions& sensor, bool has_truth);

  // ---- what each plant says of its own physics ----
  /// Size of the plant's own part of its PlantState.
  virtual int OwnStateSize() const = 0;
  /// The plant's own part of its PlantState.
  virtual std::vector<double> OwnState() const = 0;
  /// The own part at rest in curvature q with chamber pressures p (both checked).
  virtual std::vector<double> OwnRestState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                           const Eigen::Ref<const Eigen::VectorXd>& p) const = 0;
  /// The own part in curvature q moving at q̇ (both checked): OwnRestState when q̇ = 0; a plant
  /// that cannot start moving keeps this default, which refuses q̇ ≠ 0.
  virtual std::vector<double> OwnMovingState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                             const Eigen::Ref<const Eigen::VectorXd>& dq,
                                             const Eigen::Ref<const Eigen::VectorXd>& p) const;
  /// Restores the own part (OwnStateSize() values) of a state whose tail is `tip_force` and
  /// the rest; throws std::invalid_argument on values it cannot take. The core restores the tail
  /// afterwards, so it is unchanged when this throws.
  virtual void RestoreOwnState(const Eigen::VectorXd& own, const Eigen::Vector3d& tip_force) = 0;
  /// Advances the physics by dt (> 0) under command_ (sanitized): gives it to the actuator,
  /// integrates, moves time_ on. Returns kOk or kIntegratorFailure.
  virtual StepStatus Advance(double dt) = 0;
  /// Writes the true frames and pressures (and q, q̇ where the plant has them) at time_.
  virtual void MeasureTruth(Measurement* truth) = 0;

  // The shared state, read and moved on by the plants' physics.
  ArmModel model_;
  Actuator actuator_;
  Sensor sensor_;
  double time_ = 0;
  Eigen::VectorXd command_;  ///< the last sanitized command (Pa)
  Eigen::Vector3d tip_force_ = Eigen::Vector3d::Zero();

 private:
  std::string class_name_, name_;
  std::vector<Contact> no_contacts_;
};

}  // namespace softmpc
