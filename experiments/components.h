// The real components of a run, built from its scenario: the arm model from `arm`, the plant
// (cvode → CvodePlant, bullet → BulletPlant) with the scenario's obstacles and seed, the state
// estimator (default → the plants' StateEstimator; truth → ground truth q), and the controller
// through MakeController. The initial state is rest at q = 0 (initial: straight) or rest
// statically holding the reference's first point (initial: at_reference: damped least-squares
// inverse kinematics, then the static chamber pressures) or rest at a log's first q with its
// first chamber pressures (initial: {from_log: F}; a log whose q or chambers do not have the
// arm's sizes is a ConfigError naming initial.from_log).
#pragma once

#include <string>
#include <vector>

#include "experiments/runner.h"
#include "experiments/scenario.h"
#include "model/arm_model.h"

namespace softmpc {

/// Throws ConfigError (naming the scenario file and the key) for unknown types or bad options.
ComponentFactory DefaultComponentFactory();

/// The plant of a scenario's `plant` section (its type and options; the name and step_s are
/// the scenario's), with the scenario's obstacles (bullet) and the run seed driving
/// the sensor noise: what the runs use, for the Python module's make_plant. `source` names the
/// document in errors. Throws ConfigError for an unknown type or bad options.
std::unique_ptr<Plant> MakePlantFromSpec(const ComponentSpec& plant,
                                         const std::vector<ObstacleSpec>& obstacles,
                                         std::uint64_t seed, const ArmModel& arm,
                                         const std::string& source);

/// The estimator of a scenario's `estimator` section: default (the plants' StateEstimator on
/// the measured frames, with its options) or truth (the measurement's q_true, refused unless
/// plant_has_truth). Throws ConfigError naming `source` for an unknown type or bad options.
std::unique_ptr<Estimator> MakeEstimatorFromSpec(const ComponentSpec& estimator,
                                                 bool plant_has_truth, const ArmModel& arm,
                                                 const std::string& source);

/// The controller of a scenario, as the runs build it: its options with what the scenario owns
/// (the period; the obstacles for obstacle_mpc and soft_mpc, soft_mpc's joint-set targets on the
/// reference). Throws ConfigError naming the scenario file and the key.
std::unique_ptr<Controller> MakeScenarioController(const Scenario& s, const ArmModel& arm);

/// Types this build can construct (the plants and controllers linked in).
std::vector<std::string> AvailablePlantTypes();
std::vector<std::string> AvailableControllerTypes();

}  // namespace softmpc
