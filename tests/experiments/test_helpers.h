#pragma once

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "experiments/scenario.h"

namespace softmpc::testing {

inline std::string SourceDir() { return SOFTMPC_SOURCE_DIR; }
inline std::string TestData(const std::string& name) {
  return SourceDir() + "/tests/experiments/data/" + name;
}

/// Resources relative to the source tree, as the app resolves them relative to its install.
inline PathResolver SourceResolver() {
  return [](const std::string& p) { return SourceDir() + "/" + p; };
}

/// A fresh empty directory under the test temp dir.
inline std::filesystem::path TempDir(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path p =
      std::filesystem::temp_directory_path() /
      ("softmpc_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

inline std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void WriteText(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

/// Every regular file under dir (relative path → content), without softmpc's bookkeeping
/// (.softmpc-output, whose lines come in the order runs finish, and .softmpc.lock).
inline std::map<std::string, std::string> TreeContents(const std::filesystem::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    const std::string rel = std::filesystem::relative(e.path(), dir).string();
    if (rel == ".softmpc-output" || rel == ".softmpc.lock") continue;
    if (e.is_regular_file()) out[rel] = Slurp(e.path());
  }
  return out;
}

}  // namespace softmpc::testing
