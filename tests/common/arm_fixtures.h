// The shipped arms, loaded from the source tree, for tests of every library.
#pragma once

#include <string>

#include "model/arm_model.h"

namespace softmpc::testing {

/// config/arms/<file> of the source tree (e.g. "sopra.yaml", "sopra_identified.yaml").
inline std::string ShippedArmFile(const std::string& file) {
  return std::string(SOFTMPC_SOURCE_DIR) + "/config/arms/" + file;
}
inline ArmModel ShippedArm(const std::string& file) {
  return ArmModel::FromYaml(ShippedArmFile(file));
}

}  // namespace softmpc::testing
