// Shared set-up of the output-directory safety tests (tests/experiments, tests/app): errors as
// text, output trees compared without softmpc's bookkeeping, and a command killed at a point.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>

namespace softmpc::testing {

/// The message of what `f` throws, "(no error)" if it does not.
inline std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

/// Every regular file and symlink under `dir` (relative path → content, a symlink as
/// "-> target"), without softmpc's bookkeeping (.softmpc-output, .softmpc.lock): two outputs
/// with these equal hold the same results.
inline std::map<std::string, std::string> OutputTree(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::map<std::string, std::string> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    const std::string rel = fs::relative(it->path(), dir).string();
    if (rel == ".softmpc-output" || rel == ".softmpc.lock") continue;
    if (it->is_symlink()) {
      out[rel] = "-> " + fs::read_symlink(it->path(), ec).string();
    } else if (it->is_regular_file()) {
      std::ifstream in(it->path(), std::ios::binary);
      std::stringstream ss;
      ss << in.rdbuf();
      out[rel] = ss.str();
    }
  }
  return out;
}

/// Runs `command` in a forked child and SIGKILLs it after `delay` (or lets it finish first);
/// returns true if it was killed. The child leaves with _exit (no test teardown of its own).
inline bool KillAfter(const std::function<void()>& command, std::chrono::microseconds delay) {
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    int code = 0;
    try {
      command();
    } catch (...) {
      code = 1;
    }
    ::_exit(code);
  }
  const auto until = std::chrono::steady_clock::now() + delay;
  int status = 0;
  while (std::chrono::steady_clock::now() < until) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  // Its workers die with it (PR_SET_PDEATHSIG); give them a moment to be gone.
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return WIFSIGNALED(status);
}

}  // namespace softmpc::testing
