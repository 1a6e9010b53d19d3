// softmpc: model predictive control harness for soft pneumatic continuum arms.
#include <exception>
#include <filesystem>
#include <fmt/core.h>
#include <new>
#include <nlohmann/json.hpp>
#include <string>

#include "app/command_line.h"
#include "model/arm_model.h"

namespace {

// libstdc++'s "filesystem error: cannot create directories: Not a directory [/out/plots]" as
// softmpc says it: "cannot create directories '/out/plots': Not a directory".
std::string DescribeFilesystemError(const std::filesystem::filesystem_error& e) {
  std::string what = e.what();
  const std::string prefix = "filesystem error: ";
  if (what.rfind(prefix, 0) == 0) what = what.substr(prefix.size());
  const std::string reason = e.code().message();
  if (const auto at = what.find(": " + reason); at != std::string::npos) what = what.substr(0, at);
  std::string paths;
  for (const auto* p : {&e.path1(), &e.path2()})
    if (!p->empty()) paths += (paths.empty() ? " '" : " and '") + p->string() + "'";
  return what + paths + ": " + reason;
}

}  // namespace

int main(int argc, char** argv) {
  softmpc::app::CommandLine command_line;
  try {
    command_line.app().parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return command_line.app().exit(e);
  }
  try {
    return command_line.RunParsed();
  } catch (const softmpc::ConfigError& e) {
    fmt::print(stderr, "softmpc: {}\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    fmt::print(stderr,
               "softmpc: error: out of memory (the run is too large for this machine; see the "
               "work limits in config/limits.yaml)\n");
    return 1;
  } catch (const std::filesystem::filesystem_error& e) {
    // Every command names its paths; a file system call that still throws (a directory where a
    // file should go, a full disk) is said with the path and the reason, not the library's text.
    fmt::print(stderr, "softmpc: error: {}\n", DescribeFilesystemError(e));
    return 1;
  } catch (const nlohmann::json::exception& e) {
    // A JSON document was not what softmpc expected; every reader should have named the file
    // and key already, so this is a bug to report (without the library's message id).
    fmt::print(stderr, "softmpc: error: unexpected JSON content ({})\n",
               softmpc::app::StripLibraryPrefix(e.what()));
    return 1;
  } catch (const std::exception& e) {
    fmt::print(stderr, "softmpc: error: {}\n", e.what());
    return 1;
  }
}
