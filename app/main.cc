// softmpc: model predictive control harness for soft pneumatic continuum arms.
#include <exception>
#include <fmt/core.h>
#include <new>
#include <nlohmann/json.hpp>
#include <string>

#include "app/command_line.h"
#include "model/arm_model.h"

int main(int argc, char** argv) {
  softmpc::app::CommandLine command_line;
  try {
    command_line.app().parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return command_line.ReportParseError(e);
  }
  try {
    return command_line.RunParsed();
  } catch (const softmpc::ConfigError& e) {
    fmt::print(stderr, "softmpc: error: {}\n", e.what());
    return softmpc::app::kExitUsage;
  } catch (const softmpc::app::UsageError& e) {
    fmt::print(stderr, "softmpc: error: {}\n", e.what());
    return softmpc::app::kExitUsage;
  } catch (const std::bad_alloc&) {
    fmt::print(stderr,
               "softmpc: error: out of memory (the run is too large for this machine; see the "
               "work limits in config/limits.yaml)\n");
    return softmpc::app::kExitError;
  } catch (const nlohmann::json::exception& e) {
    // A JSON document was not what softmpc expected; every reader should have named the file
    // and key already, so this is a bug to report (without the library's message id).
    fmt::print(stderr, "softmpc: error: unexpected JSON content ({})\n",
               softmpc::app::StripLibraryPrefix(e.what()));
    return softmpc::app::kExitError;
  } catch (const std::exception& e) {
    fmt::print(stderr, "softmpc: error: {}\n", e.what());
    return softmpc::app::kExitError;
  }
}
