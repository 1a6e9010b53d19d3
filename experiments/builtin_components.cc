#include <fmt/core.h>

#include "experiments/components.h"
#include "model/arm_model.h"

namespace softmpc {

std::vector<std::string> AvailablePlantTypes() { return {}; }
std::vector<std::string> AvailableControllerTypes() { return {}; }

ComponentFactory DefaultComponentFactory() {
  return [](const Scenario& s) -> RunComponents {
    throw ConfigError(s.source, "plant.type",
                      fmt::format("plant type '{}' is not available in this build", s.plant.type));
  };
}

}  // namespace softmpc
