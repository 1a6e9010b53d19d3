#include "reports/gnuplot.h"

#include <fcntl.h>
#include <fmt/core.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <utility>
#include <vector>

extern char** environ;

namespace softmpc {

namespace {

// Starts `exe script` in `dir`, stdout discarded, stderr to dir/<script>.log.
pid_t SpawnGnuplot(const std::string& exe, const std::filesystem::path& dir,
                   const std::filesystem::path& script, std::string* why) {
  pid_t pid = 0;
  std::string script_s = script.string();
  std::vector<char*> argv{const_cast<char*>(exe.c_str()), const_cast<char*>(script_s.c_str()),
                          nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  // gnuplot's messages (warnings, "N frames in animation sequence") go to <script>.log; on a
  // failure its last lines are the reason given.
  const std::filesystem::path log = dir / (script.filename().string() + ".log");
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addchdir_np(&actions, dir.c_str());
  const int rc = posix_spawnp(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    *why = fmt::format("cannot run '{}': {}", exe, std::strerror(rc));
    return -1;
  }
  return pid;
}

// The outcome of a finished gnuplot: its wait status, and the log's last line on a failure.
bool GnuplotSucceeded(int status, const std::string& exe, const std::filesystem::path& dir,
                      const std::filesystem::path& script, std::string* why) {
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return true;
  std::string tail;
  std::ifstream in(dir / (script.filename().string() + ".log"));
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) tail = line;
  }
  *why = fmt::format("'{} {}' failed (exit status {}){}", exe, script.string(),
                     WIFEXITED(status) ? WEXITSTATUS(status) : -1,
                     tail.empty() ? "" : ": " + tail);
  return false;
}

}  // namespace

bool RunGnuplot(const std::string& exe, const std::filesystem::path& dir,
                const std::filesystem::path& script, std::string* why) {
  const pid_t pid = SpawnGnuplot(exe, dir, script, why);
  if (pid < 0) return false;
  int status = 0;
  waitpid(pid, &status, 0);
  return GnuplotSucceeded(status, exe, dir, script, why);
}

struct GnuplotPool::Job {
  pid_t pid;
  std::filesystem::path dir, script;
};

GnuplotPool::GnuplotPool(std::string exe, int jobs) : exe_(std::move(exe)), jobs_(std::max(1, jobs)) {}

GnuplotPool::~GnuplotPool() {
  while (!running_.empty()) ReapOne();
}

void GnuplotPool::ReapOne() {
  // The oldest first, by its own pid: a waitpid(-1) could take a child someone else waits for.
  const Job j = running_.front();
  running_.erase(running_.begin());
  int status = 0;
  while (waitpid(j.pid, &status, 0) < 0 && errno == EINTR) {
  }
  ++finished_;
  std::string why;
  if (!GnuplotSucceeded(status, exe_, j.dir, j.script, &why) && problem_.empty()) problem_ = why;
}

void GnuplotPool::Start(const std::filesystem::path& dir, const std::filesystem::path& script) {
  while (static_cast<int>(running_.size()) >= jobs_) ReapOne();
  std::string why;
  const pid_t pid = SpawnGnuplot(exe_, dir, script, &why);
  ++started_;
  if (pid < 0) {
    ++finished_;
    if (problem_.empty()) problem_ = why;
    return;
  }
  running_.push_back({pid, dir, script});
}

bool GnuplotPool::Finish(std::string* why) {
  while (!running_.empty()) ReapOne();
  if (problem_.empty()) return true;
  *why = problem_;
  return false;
}

std::string GnuplotQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("''") : std::string(1, c);
  return q + "'";
}

std::string GnuplotPanelAt(int rows, int cols, int row, int col, double bottom, double top) {
  const double h = (1 - bottom - top) / rows;
  return fmt::format("set origin {},{}\nset size {},{}\n", double(col) / cols,
                     bottom + (rows - 1 - row) * h, 1.0 / cols, h);
}

std::string GnuplotKeyPanel(double bottom, const std::vector<std::string>& entries) {
  std::string p = fmt::format(
      "set origin 0,0\nset size 1,{}\nunset border\nunset tics\nunset xlabel\nunset ylabel\n"
      "unset zlabel\nunset title\nunset grid\nset xrange [0:1]\nset yrange [0:1]\n"
      "set size noratio\nset key default\nset key center center horizontal maxrows 2 noenhanced\nplot ",
      bottom);
  for (std::size_t i = 0; i < entries.size(); ++i) p += (i ? ", " : "") + entries[i];
  p += "\nset border\nset tics\nset grid\nset xrange [*:*]\nset yrange [*:*]\n"
       "set origin 0,0\nset size 1,1\nset key default\nset key outside right noenhanced\n";
  return p;
}

std::string ControllerColour(int i) {
  // Okabe–Ito colour-blind safe palette (black is kept for the reference).
  static constexpr std::array<const char*, 7> kPalette = {
      "#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#f0e442"};
  return kPalette[static_cast<std::size_t>(i) % kPalette.size()];
}

}  // namespace softmpc
