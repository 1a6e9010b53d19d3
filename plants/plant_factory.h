// Builds a plant by name with options from a YAML file (experiments/, the app).
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "model/arm_model.h"
#include "plants/plant.h"

namespace softmpc {

/// kind "cvode" or "bullet"; options_file empty for the in-class defaults. Throws ConfigError on
/// bad options, std::invalid_argument on an unknown kind.
std::unique_ptr<Plant> MakePlant(const std::string& kind, const ArmModel& controller_arm,
                                 const std::filesystem::path& options_file = {});

}  // namespace softmpc
