// Files that cannot be lost or mixed up: every file is written to a temporary name in its
// directory and renamed into place when complete.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace softmpc {

/// Writes `content` to `path` through `path.tmp-<pid>-<n>` and a rename.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& content);
std::string ReadFile(const std::filesystem::path& path);
/// JSON with 2-space indentation and a final newline (stable across runs).
std::string FormatJson(const nlohmann::json& j);

/// Build information: git revision at build time, softmpc and library versions.
nlohmann::json BuildInfo();
std::string GitRevision();

}  // namespace softmpc
