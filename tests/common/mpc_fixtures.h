// The shipped MPC options (config/controllers/<type>.yaml of the source tree), for the tests of
// the controllers and their solvers.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "controllers/mpc_options.h"
#include "model/arm_model.h"

namespace softmpc::testing {

inline std::string ShippedControllerFile(const std::string& type) {
  return std::string(SOFTMPC_SOURCE_DIR) + "/config/controllers/" + type + ".yaml";
}
inline MpcOptions ShippedMpcOptions(const std::string& type, const ArmModel& model) {
  const std::string file = ShippedControllerFile(type);
  return LoadMpcOptions(type, model, YAML::LoadFile(file), file);
}

}  // namespace softmpc::testing
