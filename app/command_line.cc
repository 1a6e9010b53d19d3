#include "app/command_line.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

namespace softmpc::app {

std::vector<CommandEntry>& CommandRegistry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

std::string ResolveResource(const std::string& path) {
  namespace fs = std::filesystem;
  if (fs::exists(path)) return path;
  if (const char* dir = std::getenv("SOFTMPC_DATA_DIR")) {
    fs::path p = fs::path(dir) / path;
    if (fs::exists(p)) return p.string();
  }
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    fs::path p = exe.parent_path().parent_path() / "share" / "softmpc" / path;
    if (fs::exists(p)) return p.string();
  }
  return path;  // let the caller report it missing, with its own context
}

std::string StripLibraryPrefix(const std::string& what) {
  if (!what.empty() && what[0] == '[') {
    const auto end = what.find("] ");
    if (end != std::string::npos) return what.substr(end + 2);
  }
  return what;
}

CommandLine::CommandLine()
    : app_("softmpc: model predictive control of soft pneumatic continuum arms") {
  app_.require_subcommand(1);
  auto& registry = CommandRegistry();
  std::sort(registry.begin(), registry.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  for (auto& entry : registry) handles_.push_back(entry.setup(app_));
}

int CommandLine::RunParsed() {
  for (auto& handle : handles_) {
    if (handle.subcommand->parsed()) return handle.run();
  }
  return 0;
}

int CommandLine::Run(const std::vector<std::string>& args) {
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 parses from the back
  app_.parse(reversed);
  return RunParsed();
}

}  // namespace softmpc::app
