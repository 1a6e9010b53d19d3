#include "plants/plant_core.h"

#include <cmath>
#include <stdexcept>

#include "plants/mismatch.h"
#include "plants/plant_state_codec.h"

namespace softmpc {

PlantCore::PlantCore(const char* class_name, const char* name, const ArmModel& controller_arm,
                     const MismatchOptions& mismatch, const ValveOptions& valves,
                     const SensorOptions& sensor, bool has_truth)
    : model_(PlantArmModel(controller_arm, mismatch)),
      actuator_(ActuatorOptions::FromArm(model_.params(), valves)),
      sensor_(sensor, model_.num_segments() + 1, model_.num_chambers(),
              has_truth ? model_.nq() : 0),
      command_(Eigen::VectorXd::Zero(model_.num_chambers())),
      class_name_(class_name),
      name_(name) {}

StepStatus PlantCore::Step(double dt, const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures) {
  if (!(dt > 0) || !std::isfinite(dt))
    throw std::invalid_argument(class_name_ + "::Step: dt must be > 0");
  StepStatus status = StepStatus::kOk;
  if (!actuator_.Sanitize(chamber_pressures, command_)) {
    status = StepStatus::kCommandRejected;
    command_ = actuator_.last_command();
  }
  const StepStatus physics = Advance(dt);
  return physics == StepStatus::kOk ? status : physics;
}

const Measurement& PlantCore::Measure() {
  if (sensor_.Due(time_)) {
    Measurement& truth = sensor_.truth();
    truth.time_s = time_;
    MeasureTruth(&truth);
    sensor_.Sample();
  }
  return sensor_.measurement();
}

PlantState PlantCore::RestState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures) const {
  return MovingState(q, Eigen::VectorXd::Zero(q.size()), chamber_pressures, chamber_pressures);
}

PlantState PlantCore::MovingState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                  const Eigen::Ref<const Eigen::VectorXd>& dq,
                                  const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures,
                                  const Eigen::Ref<const Eigen::VectorXd>& held_command) const {
  const int nq = model_.nq(), nc = model_.num_chambers();
  if (q.size() != nq || dq.size() != nq || chamber_pressures.size() != nc ||
      held_command.size() != nc) {
    throw std::invalid_argument(class_name_ + "::RestState: q and q̇ must have " +
                                std::to_string(nq) + " and pressures " + std::to_string(nc) +
                                " entries");
  }
  if (!q.allFinite() || !dq.allFinite() || !chamber_pressures.allFinite() ||
      !held_command.allFinite()) {
    throw std::invalid_argument(class_name_ + "::RestState: non-finite q, q̇ or pressures");
  }
  Actuator actuator = actuator_;
  actuator.Reset(0.0, held_command);
  actuator.set_pressure(chamber_pressures);
  Sensor sensor = sensor_;
  sensor.Reset();
  const std::vector<double> own = dq.isZero(0.0) ? OwnRestState(q, chamber_pressures)
                                                 : OwnMovingState(q, dq, chamber_pressures);
  return PackPlantState(name_.c_str(), 0.0, own, Eigen::Vector3d::Zero(), actuator, sensor);
}

std::vector<double> PlantCore::OwnMovingState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                              const Eigen::Ref<const Eigen::VectorXd>& dq,
                                              const Eigen::Ref<const Eigen::VectorXd>& p) const {
  if (!dq.isZero(0.0)) throw std::invalid_argument(class_name_ + ": cannot start moving (q̇ ≠ 0)");
  return OwnRestState(q, p);
}

PlantState PlantCore::state() const {
  return PackPlantState(name_.c_str(), time_, OwnState(), tip_force_, actuator_, sensor_);
}

void PlantCore::Reset(const PlantState& initial) {
  // Read into copies, kept only when the plant took its own part.
  Eigen::Vector3d tip_force;
  Actuator actuator = actuator_;
  Sensor sensor = sensor_;
  const Eigen::VectorXd own = UnpackPlantState(class_name_ + "::Reset", name_.c_str(), initial,
                                               OwnStateSize(), &tip_force, &actuator, &sensor);
  RestoreOwnState(own, tip_force);
  tip_force_ = tip_force;
  actuator_ = actuator;
  sensor_ = sensor;
  command_ = actuator_.last_command();
  time_ = initial.time_s;
}

}  // namespace softmpc
