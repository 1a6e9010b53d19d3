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

#include <cmath>
#include <stdexcept>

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
  s.values =
      Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
  return s;
}

Eigen::VectorXd UnpackPlantState(const std::string& who, const char* plant, const PlantState& state,
                                 int own_size, Eigen::Vector3d* tip_force, Actuator* actuator,
                                 Sensor* sensor) {
  if (state.plant != plant)
    throw std::invalid_argument(who + ": state written by plant '" + state.plant + "'");
  if (!std::isfinite(state.time_s))
    throw std::invalid_argument(who + ": malformed state (time_s not finite)");
  const Eigen::Index size = state.values.size();
  if (size < own_size + 3) {
    throw std::invalid_argument(who + ": malformed state (" + std::to_string(size) +
                                " values, fewer than the plant's own " + std::to_string(own_size) +
                                " and the tip force's 3)");
  }
  *tip_force = state.values.segment<3>(own_size);
  int pos = own_size + 3;
  try {
    actuator->ReadState(state.values, &pos);
    sensor->ReadState(state.values, &pos);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(who + ": malformed state (" + e.what() + ")");
  }
  if (pos != size) {
    throw std::invalid_argument(who + ": malformed state (" + std::to_string(size) + " values, " +
                                std::to_string(pos) + " expected)");
  }
  return state.values.head(own_size);
}

}  // namespace softmpc
