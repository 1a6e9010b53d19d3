// How scenario and suite files find the files they name (arm files, scenarios): ResolvePath
// (as given, next to the naming file, then the installed resources, with a notice when a
// user's file falls back on those) and NotFound, the message when none has it.
#include <fmt/core.h>

#include <filesystem>
#include <mutex>
#include <set>
#include <string>
#include <utility>

#include "experiments/output.h"
#include "experiments/scenario_internal.h"

namespace softmpc {

namespace fs = std::filesystem;

namespace {

// Is `file` one of the resources `found` came from (the same resource root: `found` minus the
// `path` it was asked for)? Then a path in it is the shipped files' own business.
bool IsUnderResourceRoot(const std::string& file, const std::string& found,
                         const std::string& path) {
  const std::string tail = fs::path(path).lexically_normal().string();
  const std::string whole = fs::path(found).lexically_normal().string();
  if (whole.size() < tail.size() || whole.compare(whole.size() - tail.size(), tail.size(), tail))
    return false;
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(whole.substr(0, whole.size() - tail.size()), ec);
  const fs::path f = fs::weakly_canonical(file, ec);
  if (ec) return false;
  const std::string r = root.string(), s = f.string();
  return s.size() > r.size() && s.compare(0, r.size(), r) == 0;
}

// Is `file` a shipped file: under the resources' root, or a copy of the resource its path names
// from its last "config/" on (the source tree's config/scenarios/circle.yaml is the installed
// one)? Shipped files name other resources as "config/..." wherever they are installed.
bool IsShippedFile(const std::string& file, const std::string& found, const std::string& path,
                   const PathResolver& resolve) {
  if (IsUnderResourceRoot(file, found, path)) return true;
  std::error_code ec;
  const std::string whole = fs::absolute(file, ec).lexically_normal().string();
  const std::size_t at = whole.rfind("/config/");
  if (ec || at == std::string::npos) return false;
  const std::string tail = whole.substr(at + 1);
  const std::string shipped = resolve(tail);
  if (shipped == tail || !fs::is_regular_file(shipped, ec)) return false;
  return fs::equivalent(shipped, file, ec) || ReadFile(shipped) == ReadFile(file);
}

// One line on stderr (once per file and path) when a user's file names a relative path that
// neither the working directory nor the file's own directory has, and the installed resources
// do: the file used is then not the one next to theirs, which they may have meant.
void NoticeResourceFallback(const std::string& file, const std::string& path,
                            const std::string& found) {
  static std::mutex mutex;
  static std::set<std::pair<std::string, std::string>> told;
  std::lock_guard<std::mutex> lock(mutex);
  if (!told.insert({file, path}).second) return;
  const fs::path sibling = (fs::path(file).parent_path() / path).lexically_normal();
  fmt::print(stderr,
             "softmpc: note: {} names '{}', found neither from the working directory nor next to "
             "it ({}); using softmpc's {}\n",
             file, path, sibling.string(), found);
}

}  // namespace

namespace scenario_internal {

// A path as given if it exists, else relative to the directory of `relative_to`, else through
// the resolver (with a notice when `relative_to` is not a shipped file); unchanged
// if none exists (the caller reports it, with NotFound). A file found from the working
// directory or next to `relative_to` is returned absolute: the run's meta.json records it, and
// the report, which may run from another directory, must read the same file.
std::string ResolvePath(const std::string& path, const std::string& relative_to,
                        const PathResolver& resolve) {
  std::error_code ec;
  auto absolute = [&](const fs::path& p) {
    const fs::path a = fs::absolute(p, ec);
    return (ec ? p : a).lexically_normal().string();
  };
  if (fs::exists(path, ec)) return absolute(path);
  if (!fs::path(path).is_absolute()) {
    const fs::path sibling = fs::path(relative_to).parent_path() / path;
    if (fs::exists(sibling, ec)) return absolute(sibling);
  }
  if (!resolve) return path;
  const std::string found = resolve(path);
  if (found != path && fs::exists(found, ec) && !IsShippedFile(relative_to, found, path, resolve))
    NoticeResourceFallback(relative_to, path, found);
  return found;
}

// Why ResolvePath found nothing: the places it looked.
std::string NotFound(const std::string& what, const std::string& path,
                     const std::string& relative_to) {
  if (fs::path(path).is_absolute()) return fmt::format("{} '{}' not found", what, path);
  const fs::path sibling = (fs::path(relative_to).parent_path() / path).lexically_normal();
  return fmt::format(
      "{} '{}' not found (looked for it from the working directory, next to the file as {}, and "
      "among softmpc's installed files)",
      what, path, sibling.string());
}

}  // namespace scenario_internal

}  // namespace softmpc
