// The real components of a run, built from its scenario: the arm model from `arm`, the plant
// (cvode → CvodePlant, bullet → BulletPlant) with the scenario's obstacles and seed, the state
// estimator (default → the plants' StateEstimator; truth → ground truth q), and the controller
// through MakeController. The initial state is rest at q = 0 (initial: straight) or rest
// statically holding the reference's first point (initial: at_reference: damped least-squares
// inverse kinematics, then the static chamber pressures).
#pragma once

#include <string>
#include <vector>

#include "experiments/runner.h"

namespace softmpc {

/// Throws ConfigError (naming the scenario file and the key) for unknown types or bad options.
ComponentFactory DefaultComponentFactory();

/// Types this build can construct (the plants and controllers linked in).
std::vector<std::string> AvailablePlantTypes();
std::vector<std::string> AvailableControllerTypes();

}  // namespace softmpc
