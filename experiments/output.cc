#include "experiments/output.h"

#include <fmt/core.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <atomic>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "experiments/git_revision.h"

namespace softmpc {

void WriteFileAtomic(const std::filesystem::path& path, const std::string& content) {
  static std::atomic<long> counter{0};
  const std::filesystem::path tmp =
      path.string() + fmt::format(".tmp-{}-{}", static_cast<long>(::getpid()), counter++);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(fmt::format("cannot write {}", tmp.string()));
    out << content;
    out.flush();
    if (!out) throw std::runtime_error(fmt::format("write to {} failed", tmp.string()));
  }
  std::filesystem::rename(tmp, path);
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("cannot read {}", path.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool IsSoftmpcOutput(const std::filesystem::path& dir) {
  std::error_code ec;
  return std::filesystem::is_directory(dir, ec) &&
         (std::filesystem::is_regular_file(dir / "suite.json", ec) ||
          std::filesystem::is_regular_file(dir / "meta.json", ec));
}

namespace {

std::filesystem::path Canonical(const std::filesystem::path& p) {
  std::error_code ec;
  std::filesystem::path c = std::filesystem::weakly_canonical(std::filesystem::absolute(p), ec);
  if (ec) c = std::filesystem::absolute(p).lexically_normal();
  // No trailing separator, so "a/" and "a" compare equal.
  if (c.has_relative_path() && c.filename().empty()) c = c.parent_path();
  return c;
}

// `inner` is `outer` or lies inside it (both canonical).
bool Within(const std::filesystem::path& inner, const std::filesystem::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i) {
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

}  // namespace

bool PathsOverlap(const std::filesystem::path& a, const std::filesystem::path& b) {
  const auto ca = Canonical(a), cb = Canonical(b);
  return Within(ca, cb) || Within(cb, ca);
}

void CheckReplaceable(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(dir, ec))) return;
  const fs::path c = Canonical(dir);
  auto refuse = [&](const std::string& why) {
    throw std::runtime_error(
        fmt::format("refusing to replace '{}' with --force: {}", dir.string(), why));
  };
  if (c == c.root_path()) refuse("it is the file system root");
  if (const char* home = std::getenv("HOME"); home && *home && Canonical(home) == c)
    refuse("it is $HOME");
  if (Within(Canonical(fs::current_path(ec)), c))
    refuse("it is the working directory or one of its parents");
  if (!fs::is_directory(dir, ec)) refuse("it is not a directory");
  if (!IsSoftmpcOutput(dir)) {
    refuse(
        "it is not a softmpc output directory (no suite.json or meta.json in it); remove it "
        "yourself or choose another --out");
  }
}

std::string FormatJson(const nlohmann::json& j) { return j.dump(2) + "\n"; }

std::string GitRevision() { return SOFTMPC_GIT_REVISION; }

nlohmann::json BuildInfo() {
  return nlohmann::json{
      {"softmpc_version", SOFTMPC_VERSION},
      {"git_revision", SOFTMPC_GIT_REVISION},
      {"build_type", SOFTMPC_BUILD_TYPE},
      {"compiler", fmt::format("{} {}", SOFTMPC_COMPILER_ID, SOFTMPC_COMPILER_VERSION)},
      {"eigen",
       fmt::format("{}.{}.{}", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION)},
      {"fmt", FMT_VERSION},
      {"nlohmann_json", fmt::format("{}.{}.{}", NLOHMANN_JSON_VERSION_MAJOR,
                                    NLOHMANN_JSON_VERSION_MINOR, NLOHMANN_JSON_VERSION_PATCH)},
  };
}

}  // namespace softmpc
