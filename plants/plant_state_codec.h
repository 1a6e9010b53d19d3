// The layout every plant's PlantState ends with, so state() and RestState() of each plant write
// it the same way: [the plant's own values..., tip force (3, N), actuator state, sensor state].
#pragma once

#include <Eigen/Core>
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

}  // namespace softmpc
