// --allow-large and the work limits of config/limits.yaml, and the output flags (--quiet,
// --force, --resume, --no-plots), shared by the commands that run.
#pragma once

#include <fmt/core.h>

#include <filesystem>
#include <string>

#include "app/command_registry.h"
#include "experiments/work_limits.h"
#include "reports/workflow.h"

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

/// The workflow options the running commands share: progress, work limits, what to do with an
/// existing output directory (--force replaces what softmpc wrote, once the new output is
/// complete; --resume keeps finished runs; neither refuses) and plots.
inline WorkflowOptions CommonWorkflowOptions(bool quiet, bool allow_large, bool force, bool resume,
                                             bool no_plots) {
  WorkflowOptions o;
  o.suite.quiet = quiet;
  o.suite.limits = LoadAppWorkLimits(allow_large);
  o.suite.existing = force    ? ExistingOutput::kOverwrite
                     : resume ? ExistingOutput::kResume
                              : ExistingOutput::kRefuse;
  o.report_options.plots = !no_plots;
  if (!quiet)
    o.report_options.plot.progress = [](const std::string& line) {
      fmt::print(stderr, "softmpc: {}\n", line);
    };
  return o;
}

}  // namespace softmpc::app
