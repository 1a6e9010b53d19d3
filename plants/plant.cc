#include "plants/plant.h"

namespace softmpc {

const char* ToString(StepStatus status) {
  switch (status) {
    case StepStatus::kOk:
      return "ok";
    case StepStatus::kIntegratorFailure:
      return "integrator_failure";
    case StepStatus::kCommandRejected:
      return "command_rejected";
  }
  return "unknown";
}

}  // namespace softmpc

#include "plants/plant_state_codec.h"

namespace softmpc {

PlantState PackPlantState(const char* plant, double time_s, std::vector<double> values,
                          const Eigen::Vector3d& tip_force, const Actuator& actuator,
                          const Sensor& sensor) {
  values.insert(values.end(), tip_force.data(), tip_force.data() + 3);
  actuator.AppendState(&values);
  sensor.AppendState(&values);
  PlantState s;
  s.plant = plant;
  s.time_s = time_s;
  s.values = Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
  return s;
}

}  // namespace softmpc
