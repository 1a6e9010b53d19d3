// --allow-large and the work limits of config/limits.yaml, shared by the commands that run.
#pragma once

#include <filesystem>
#include <string>

#include "app/command_registry.h"
#include "experiments/work_limits.h"

namespace softmpc::app {

inline WorkLimits LoadAppWorkLimits(bool allow_large) {
  const std::string file = ResolveResource("config/limits.yaml");
  std::error_code ec;
  WorkLimits limits =
      std::filesystem::is_regular_file(file, ec) ? LoadWorkLimits(file) : WorkLimits{};
  limits.allow_large = allow_large;
  return limits;
}

inline void AddAllowLargeFlag(CLI::App* cmd, bool* flag) {
  cmd->add_flag("--allow-large", *flag,
                "Run even beyond the work limits of config/limits.yaml (prints the estimate)");
}

}  // namespace softmpc::app
