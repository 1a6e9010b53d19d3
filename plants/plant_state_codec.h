// The layout every plant's PlantState ends with, so state() and RestState() of each plant write
// it the same way and Reset() reads it back the same way: [the plant's own values..., tip force
// (3, N), actuator state, sensor state].
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "plants/actuator.h"
#include "plants/plant.h"
#include "plants/sensor.h"

namespace softmpc {

/// Appends the tip force, the actuator's and the sensor's state to `values` (the plant's own
/// physics state) and wraps the result as the PlantState of `plant` at `time_s`.
PlantState PackPlantState(const char* plant, double time_s, std::vector<double> values,
                          const Eigen::Vector3d& tip_force, const Actuator& actuator,
                          const Sensor& sensor);

/// The inverse of PackPlantState: returns the plant's own `own_size` values of `state` and reads
/// the rest into `tip_force`, `actuator` and `sensor` (built with the plant's options, which
/// size the tail). Throws std::invalid_argument, the message starting with `who`, when `state`
/// was written by another plant than `plant`, its time is not finite or its values are not
/// exactly `own_size` values and the tail; the outputs may then be partly written, so callers
/// pass copies and keep them only on success.
Eigen::VectorXd UnpackPlantState(const std::string& who, const char* plant, const PlantState& state,
                                 int own_size, Eigen::Vector3d* tip_force, Actuator* actuator,
                                 Sensor* sensor);

}  // namespace softmpc
