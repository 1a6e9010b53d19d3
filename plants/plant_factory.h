// Builds a plant by type from its options, the one place that maps a type to a plant: the app
// (options from a file) and experiments/ (a scenario's plant section) both build through it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "model/arm_model.h"
#include "model/obstacle.h"
#include "plants/plant.h"

namespace YAML {
class Node;
}

namespace softmpc {

/// type "cvode", "bullet" or "twin". `options` is a map as config/plants/<type>.yaml (null: the
/// in-class defaults); `obstacles` are added to the bullet plant's own (the cvode plant has no
/// collision geometry); `sensor_seed`, if given, replaces the options' sensor.seed before they are
/// read. Throws ConfigError(options_source, key, why) on bad options and ConfigError(source,
/// "plant.type", why) on an unknown type.
std::unique_ptr<Plant> MakePlant(const std::string& type, const ArmModel& controller_arm,
                                 const YAML::Node& options, const std::vector<Obstacle>& obstacles,
                                 std::optional<std::uint64_t> sensor_seed,
                                 const std::string& source, const std::string& options_source);

/// The same with the options of a YAML file (LoadPlantOptionsYaml; empty for the in-class
/// defaults), errors naming the file. The app's commands, which take the type from --plant.
std::unique_ptr<Plant> MakePlant(const std::string& type, const ArmModel& controller_arm,
                                 const std::filesystem::path& options_file = {});

}  // namespace softmpc
