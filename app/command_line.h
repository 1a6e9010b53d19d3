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

/// softmpc's exit statuses, as README.md and experiments/README.md state them (and --help's
/// footer): 0 success, 1 any other error, 2 a usage or configuration error (the command line or
/// a configuration file refused; nothing was run), 3 a run did not complete (plant failure or
/// early end; `paper --check`: a claim failed), 130 interrupted (Ctrl-C).
inline constexpr int kExitError = 1;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitIncomplete = 3;
inline constexpr int kExitInterrupted = 130;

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
  /// What main() does with a parse error: --help and --version print to stdout (exit 0); any
  /// other is a usage error: "softmpc: error: ..." and where the command's help is, on stderr,
  /// exit status 2 (not CLI11's own codes 105, 106, 109, ...).
  int ReportParseError(const CLI::ParseError& e);

 private:
  CLI::App app_;
  std::vector<CommandHandle> handles_;
};

}  // namespace softmpc::app
