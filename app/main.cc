// softmpc: model predictive control harness for soft pneumatic continuum arms.
#include <exception>
#include <filesystem>
#include <fmt/core.h>
#include <new>
#include <nlohmann/json.hpp>
#include <string>

#include "app/command_line.h"
#include "experiments/suite_runner.h"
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

// An argument as a shell reads it back.
std::string ShellWord(const std::string& word) {
  const bool plain = !word.empty() && word.find_first_not_of(
                                          "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                          "0123456789_./=:,+@%-") == std::string::npos;
  if (plain) return word;
  std::string quoted = "'";
  for (const char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

// The command line as typed, with --resume: what continues an interrupted run or suite.
std::string ResumeCommand(int argc, char** argv) {
  std::string line;
  bool resume = false;
  for (int i = 0; i < argc; ++i) {
    resume = resume || std::string(argv[i]) == "--resume";
    line += (i ? " " : "") + ShellWord(argv[i]);
  }
  return resume ? line : line + " --resume";
}

}  // namespace

int main(int argc, char** argv) {
  softmpc::app::CommandLine command_line;
  try {
    command_line.app().parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return command_line.ReportParseError(e);
  }
  try {
    return command_line.RunParsed();
  } catch (const softmpc::SuiteInterrupted& e) {
    if (e.kept && e.finished == 0)
      fmt::print(stderr,
                 "softmpc: interrupted before a run finished ({} to do, in {}); continue with:\n"
                 "  {}\n",
                 e.total, e.out.string(), ResumeCommand(argc, argv));
    else if (e.kept)
      fmt::print(stderr,
                 "softmpc: interrupted: {} of {} runs finished and are kept in {}; continue "
                 "with:\n  {}\n",
                 e.finished, e.total, e.out.string(), ResumeCommand(argc, argv));
    else
      fmt::print(stderr,
                 "softmpc: interrupted: nothing was replaced, {} is as it was (--force swaps the "
                 "new output in only once it is complete)\n",
                 e.out.string());
    return softmpc::app::kExitInterrupted;
  } catch (const softmpc::Cancelled&) {
    fmt::print(stderr, "softmpc: interrupted\n");
    return softmpc::app::kExitInterrupted;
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
  } catch (const std::filesystem::filesystem_error& e) {
    // Every command names its paths; a file system call that still throws (a directory where a
    // file should go, a full disk) is said with the path and the reason, not the library's text.
    fmt::print(stderr, "softmpc: error: {}\n", DescribeFilesystemError(e));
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
