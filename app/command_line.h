// Every registered command on one CLI::App. main() parses argv into it and reports what the
// command throws; the Python module (python/) parses an argument list the same way and turns
// what the command throws into Python exceptions, so both take the same options and give the
// same messages.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "app/command_registry.h"

namespace softmpc::app {

/// "softmpc 0.1.0 (git c6a3234…)": the project's CMake version, and the git revision of the
/// source tree when the build recorded one (experiments/git_revision.cmake).
std::string VersionString();

/// "[json.exception.type_error.305] cannot use ..." -> "cannot use ...".
std::string StripLibraryPrefix(const std::string& what);

class CommandLine {
 public:
  CommandLine();
  CLI::App& app() { return app_; }
  /// Runs the subcommand the last parse chose; returns its exit code. Exceptions propagate.
  int RunParsed();
  /// Parses args (without the program name), then RunParsed(). CLI::ParseError propagates.
  int Run(const std::vector<std::string>& args);

 private:
  CLI::App app_;
  std::vector<CommandHandle> handles_;
};

}  // namespace softmpc::app
