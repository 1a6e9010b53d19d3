// softmpc: model predictive control harness for soft pneumatic continuum arms.
#include <algorithm>
#include <exception>
#include <filesystem>
#include <fmt/core.h>
#include <cstdlib>

#include "app/command_registry.h"
#include "model/arm_model.h"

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

}  // namespace softmpc::app

int main(int argc, char** argv) {
  using softmpc::app::CommandRegistry;
  CLI::App app{"softmpc: model predictive control of soft pneumatic continuum arms"};
  app.require_subcommand(1);
  auto& registry = CommandRegistry();
  std::sort(registry.begin(), registry.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  std::vector<softmpc::app::CommandHandle> handles;
  for (auto& entry : registry) handles.push_back(entry.setup(app));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    for (auto& handle : handles) {
      if (handle.subcommand->parsed()) return handle.run();
    }
    return 0;
  } catch (const softmpc::ConfigError& e) {
    fmt::print(stderr, "softmpc: {}\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    fmt::print(stderr, "softmpc: error: {}\n", e.what());
    return 1;
  }
}
