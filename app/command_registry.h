// Subcommands of the `softmpc` executable register themselves here: each app/*_command.cc
// defines one static CommandRegistrar, so adding a command touches no other file.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace softmpc::app {

/// What a command's setup returns: its subcommand, and what to run (returning the process exit
/// code) when that subcommand was chosen on the command line.
struct CommandHandle {
  CLI::App* subcommand = nullptr;
  std::function<int()> run;
};
/// Adds the subcommand to the top-level app (options bound to state the closure owns).
using CommandSetup = std::function<CommandHandle(CLI::App& parent)>;

struct CommandEntry {
  std::string name;
  CommandSetup setup;
};

std::vector<CommandEntry>& CommandRegistry();

struct CommandRegistrar {
  CommandRegistrar(std::string name, CommandSetup setup) {
    CommandRegistry().push_back({std::move(name), std::move(setup)});
  }
};

/// A value on the command line that a command refuses (CLI11's parser refuses the rest): a
/// usage error, which main() reports as "softmpc: error: ..." with exit status 2, as it does a
/// parse error and a configuration error (ConfigError). An std::invalid_argument, so the Python
/// module raises ValueError for it as before.
struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// Resolves a resource shipped with softmpc (e.g. "config/arms/sopra.yaml"): the path itself if
/// it exists, else relative to $SOFTMPC_DATA_DIR, else relative to <executable>/../share/softmpc
/// (the install and build-tree layout).
std::string ResolveResource(const std::string& path);

}  // namespace softmpc::app
