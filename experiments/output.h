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

/// True if `dir` is a directory softmpc wrote: it holds suite.json (run, suite, merge) or
/// meta.json (one run directory).
bool IsSoftmpcOutput(const std::filesystem::path& dir);

/// Throws std::runtime_error (naming `dir` and the reason) unless `dir` may be deleted and
/// rewritten by --force: it must not exist, or be a softmpc output directory (IsSoftmpcOutput)
/// that is not `/`, $HOME, the working directory or one of its parents.
void CheckReplaceable(const std::filesystem::path& dir);

/// `a` and `b` (existing or not) name the same place, or one lies inside the other; compared
/// after making both absolute and resolving the symlinks of their existing parts.
bool PathsOverlap(const std::filesystem::path& a, const std::filesystem::path& b);

/// Build information: git revision at build time, softmpc and library versions.
nlohmann::json BuildInfo();
std::string GitRevision();

}  // namespace softmpc
