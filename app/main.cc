// softmpc: model predictive control harness for soft pneumatic continuum arms.
#include <algorithm>
#include <exception>
#include <filesystem>
#include <fmt/core.h>
#include <cstdlib>
#include <new>
#include <nlohmann/json.hpp>
#include <string>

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

namespace {

// "[json.exception.type_error.305] cannot use ..." -> "cannot use ...".
std::string StripLibraryPrefix(const std::string& what) {
  if (!what.empty() && what[0] == '[') {
    const auto end = what.find("] ");
    if (end != std::string::npos) return what.substr(end + 2);
  }
  return what;
}

}  // namespace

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
  } catch (const std::bad_alloc&) {
    fmt::print(stderr,
               "softmpc: error: out of memory (the run is too large for this machine; see the "
               "work limits in config/limits.yaml)\n");
    return 1;
  } catch (const nlohmann::json::exception& e) {
    // A JSON document was not what softmpc expected; every reader should have named the file
    // and key already, so this is a bug to report (without the library's message id).
    fmt::print(stderr, "softmpc: error: unexpected JSON content ({})\n",
               StripLibraryPrefix(e.what()));
    return 1;
  } catch (const std::exception& e) {
    fmt::print(stderr, "softmpc: error: {}\n", e.what());
    return 1;
  }
}
