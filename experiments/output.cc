#include "experiments/output.h"

#include <fmt/core.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <atomic>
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
