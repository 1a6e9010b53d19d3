#include "app/command_line.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#if defined(SOFTMPC_HAVE_GIT_REVISION)
#include "experiments/git_revision.h"  // generated at build time (experiments/git_revision.cmake)
#endif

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

std::string VersionString() {
#if defined(SOFTMPC_HAVE_GIT_REVISION)
  const std::string revision = SOFTMPC_GIT_REVISION;
#else
  const std::string revision = "unknown";
#endif
  std::string v = std::string("softmpc ") + SOFTMPC_VERSION;
  if (revision != "unknown") v += " (git " + revision + ")";
  return v;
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
  app_.set_version_flag("--version", VersionString(),
                        "Print the version (and the git revision this build was made from)");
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
