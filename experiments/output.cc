#include "experiments/output.h"

#include <fmt/core.h>
#include <fcntl.h>
#include <stdio.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <atomic>
#include <cstdlib>
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <mutex>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "experiments/git_revision.h"

#ifndef RENAME_EXCHANGE
#define RENAME_EXCHANGE (1 << 1)
#endif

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

namespace {

namespace fs = std::filesystem;

constexpr const char* kRecordHeader = "softmpc-output 1";

struct Entry {
  std::string rel;  // '/'-separated; a directory ends with '/'
  bool symlink = false;
};

[[noreturn]] void Fail(const std::string& what, const fs::path& p, const std::string& why) {
  throw std::runtime_error(fmt::format("cannot {} '{}': {}", what, p.string(), why));
}

std::vector<Entry> Walk(const fs::path& dir) {
  std::vector<Entry> out;
  std::error_code ec;
  auto it = fs::recursive_directory_iterator(dir, ec);
  if (ec) Fail("read", dir, ec.message());
  for (; it != fs::end(it); it.increment(ec)) {
    if (ec) Fail("read", dir, ec.message());
    std::string rel = it->path().lexically_relative(dir).generic_string();
    std::error_code tec;
    const bool link = it->is_symlink(tec);
    if (!link && it->is_directory(tec)) rel += "/";
    out.push_back({rel, link});
  }
  if (ec) Fail("read", dir, ec.message());
  std::sort(out.begin(), out.end(), [](const Entry& a, const Entry& b) { return a.rel < b.rel; });
  return out;
}

// The record's entries; *present is false when there is no valid record.
std::set<std::string> ReadRecord(const fs::path& dir, bool* present) {
  *present = false;
  std::ifstream in(dir / kOutputRecord, std::ios::binary);
  if (!in) return {};
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  std::set<std::string> out;
  std::size_t at = 0;
  bool first = true;
  while (at < text.size()) {
    const std::size_t nl = text.find('\n', at);
    if (nl == std::string::npos) break;  // a line cut short by a kill: not yet written
    const std::string line = text.substr(at, nl - at);
    at = nl + 1;
    if (first) {
      if (line != kRecordHeader) return {};
      first = false;
      continue;
    }
    if (!line.empty()) out.insert(line);
  }
  *present = !first;
  return out;
}

bool IsBookkeeping(const std::string& rel) { return rel == kOutputRecord || rel == kOutputLock; }

// softmpc's leftovers of an interrupted write: a ".tmp-*" name (run directories being
// assembled) or WriteFileAtomic's "*.tmp-<pid>-<n>".
bool IsTemporaryName(const std::string& name) {
  static const std::regex atomic(R"(.+\.tmp-[0-9]+-[0-9]+)");
  return name.rfind(".tmp-", 0) == 0 || std::regex_match(name, atomic);
}

std::string Describe(const std::vector<std::string>& list, std::size_t more) {
  std::string s;
  for (const auto& e : list) s += (s.empty() ? "" : ", ") + e;
  if (more > 0) s += fmt::format(" and {} more", more);
  return s;
}

}  // namespace

bool IsSoftmpcOutput(const fs::path& dir) {
  std::error_code ec;
  bool present = false;
  if (!fs::is_directory(dir, ec)) return false;
  (void)ReadRecord(dir, &present);
  return present;
}

std::vector<std::string> TreeEntries(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : Walk(dir)) out.push_back(e.rel);
  return out;
}

std::vector<std::string> ForeignEntries(const fs::path& dir, std::size_t max) {
  bool present = false;
  const std::set<std::string> record = ReadRecord(dir, &present);
  std::vector<std::string> out;
  for (const auto& e : Walk(dir)) {
    if (out.size() >= max) break;
    if (e.symlink) {
      out.push_back(e.rel + " (a symlink)");
      continue;
    }
    if (IsBookkeeping(e.rel) || record.count(e.rel)) continue;
    // Inside a recorded directory (or at the top), a temporary name and all under it.
    bool temporary = false;
    std::size_t start = 0;
    while (!temporary && start < e.rel.size()) {
      std::size_t slash = e.rel.find('/', start);
      if (slash == std::string::npos) slash = e.rel.size();
      const std::string prefix = e.rel.substr(0, start);  // "" or "a/b/"
      if ((prefix.empty() || record.count(prefix)) &&
          IsTemporaryName(e.rel.substr(start, slash - start)))
        temporary = true;
      start = slash + 1;
    }
    if (!temporary) out.push_back(e.rel);
  }
  return out;
}

void RecordOutput(const fs::path& dir, const std::vector<std::string>& entries) {
  const fs::path file = dir / kOutputRecord;
  const int fd = ::open(file.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd < 0) Fail("write softmpc's record", file, std::strerror(errno));
  struct stat st {};
  std::string text;
  if (::fstat(fd, &st) == 0 && st.st_size == 0) text = std::string(kRecordHeader) + "\n";
  for (const auto& e : entries) text += e + "\n";
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      Fail("write softmpc's record", file, why);
    }
    done += static_cast<std::size_t>(n);
  }
  ::close(fd);
}

void RefuseSymlinks(const fs::path& dir, const std::string& what) {
  std::vector<std::string> links;
  std::size_t more = 0;
  for (const auto& e : Walk(dir)) {
    if (!e.symlink) continue;
    if (links.size() < 5)
      links.push_back("'" + (dir / e.rel).string() + "'");
    else
      ++more;
  }
  if (links.empty()) return;
  throw std::runtime_error(fmt::format(
      "{}: {} {} a symlink; softmpc neither writes nor follows symlinks inside output and shard "
      "directories (put the directory or file itself there)",
      what, Describe(links, more), links.size() + more > 1 ? "are each" : "is"));
}

void CheckReplaceable(const fs::path& dir, const std::vector<fs::path>& inputs) {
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
  for (const auto& input : inputs) {
    if (!input.empty() && Within(Canonical(input), c))
      refuse(fmt::format("it holds '{}', which this command reads; move it out or choose another "
                         "--out",
                         input.string()));
  }
  if (!IsSoftmpcOutput(dir)) {
    const std::vector<std::string> there = TreeEntries(dir);
    std::vector<std::string> shown(there.begin(), there.begin() + std::min<std::size_t>(5, there.size()));
    refuse(fmt::format(
        "it is not a softmpc output directory (no {} record of what softmpc wrote; a meta.json "
        "or suite.json alone does not make one) and holds {}; remove it yourself or choose "
        "another --out",
        kOutputRecord, Describe(shown, there.size() - shown.size())));
  }
  const std::vector<std::string> foreign = ForeignEntries(dir, 11);
  if (!foreign.empty()) {
    std::vector<std::string> shown(foreign.begin(),
                                   foreign.begin() + std::min<std::size_t>(10, foreign.size()));
    refuse(fmt::format("it holds what softmpc did not write: {}; move that out or choose another "
                       "--out",
                       Describe(shown, foreign.size() - shown.size())));
  }
}

namespace {
std::mutex g_locks_mutex;
std::set<int> g_lock_fds;  // the lock files this process holds open
}  // namespace

void OutputLock::CloseInChild() {
  // After fork only this thread runs; the set is not being changed.
  for (const int fd : g_lock_fds) ::close(fd);
  g_lock_fds.clear();
}

OutputLock::OutputLock(const fs::path& dir) {
  const fs::path file = dir / kOutputLock;
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd_ < 0) Fail("open the lock file", file, std::strerror(errno));
  auto in_use = [&]() {
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(fmt::format(
        "output directory '{}' is in use by another softmpc command (it holds {}); wait for it "
        "to finish or choose another --out",
        dir.string(), file.string()));
  };
  // A worker of a suite killed a moment ago may hold it until it has died (PR_SET_PDEATHSIG is
  // asynchronous): a short grace before calling the directory in use.
  int tries = 0;
  while (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EINTR) continue;
    if (errno == EWOULDBLOCK && ++tries < 50) {
      ::usleep(10000);
      continue;
    }
    if (errno == EWOULDBLOCK) in_use();
    const std::string why = std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
    Fail("lock", file, why);
  }
  // Locked, but is it still the directory's lock file (not one another command swapped out)?
  struct stat held {}, now {};
  if (::fstat(fd_, &held) != 0 || ::lstat(file.c_str(), &now) != 0 || held.st_ino != now.st_ino ||
      held.st_dev != now.st_dev)
    in_use();
  std::lock_guard<std::mutex> lock(g_locks_mutex);
  g_lock_fds.insert(fd_);
}

OutputLock& OutputLock::operator=(OutputLock&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) {
      std::lock_guard<std::mutex> lock(g_locks_mutex);
      g_lock_fds.erase(fd_);
      ::close(fd_);
    }
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

OutputLock::~OutputLock() {
  if (fd_ >= 0) {
    std::lock_guard<std::mutex> lock(g_locks_mutex);
    g_lock_fds.erase(fd_);
    ::close(fd_);
  }
}

OutputDirectory::OutputDirectory(const fs::path& out, ExistingOutput existing,
                                 const std::vector<fs::path>& inputs, bool always_stage)
    : out_(out), dir_(out) {
  try {
    std::error_code ec;
    const bool exists = fs::exists(fs::symlink_status(out, ec));
    ec.clear();
    if (exists && !fs::is_directory(out, ec))
      throw std::runtime_error(
          fmt::format("output '{}' exists and is not a directory", out.string()));
    const bool nonempty = exists && !fs::is_empty(out, ec);
    if (ec) Fail("read", out, ec.message());
    auto stage = [&]() {
      fs::path abs = fs::weakly_canonical(fs::absolute(out));
      if (abs.filename().empty()) abs = abs.parent_path();
      out_ = abs;
      const fs::path parent = abs.parent_path();
      fs::create_directories(parent, ec);
      if (ec) Fail("create", parent, ec.message());
      std::string name = (parent / ("." + abs.filename().string() + ".softmpc-new-XXXXXX")).string();
      if (::mkdtemp(name.data()) == nullptr)
        Fail("create a directory beside", out, fmt::format("{}: {}", name, std::strerror(errno)));
      dir_ = name;
      staged_ = true;
      staged_lock_ = OutputLock(dir_);
      RecordOutput(dir_, {});
    };
    if (nonempty) {
      switch (existing) {
        case ExistingOutput::kRefuse:
          throw std::runtime_error(fmt::format(
              "output directory '{}' already exists; use --force to overwrite it{}", out.string(),
              always_stage ? "" : " or --resume to continue it"));
        case ExistingOutput::kOverwrite:
          CheckReplaceable(out, inputs);
          lock_ = OutputLock(out);
          CheckReplaceable(out, inputs);  // again under the lock: nothing changed meanwhile
          stage();
          break;
        case ExistingOutput::kResume:
          lock_ = OutputLock(out);
          RefuseSymlinks(out, fmt::format("cannot resume '{}'", out.string()));
          resuming_ = true;
          if (IsSoftmpcOutput(out)) {
            for (const auto& f : ForeignEntries(out, static_cast<std::size_t>(-1)))
              foreign_at_start_.insert(f);
          } else {
            for (const auto& f : TreeEntries(out)) foreign_at_start_.insert(f);
          }
          break;
      }
    } else if (always_stage) {
      stage();
    } else {
      fs::create_directories(out, ec);
      if (ec) Fail("create", out, ec.message());
      lock_ = OutputLock(out);
      for (const auto& e : TreeEntries(out)) {
        if (!IsBookkeeping(e))
          throw std::runtime_error(fmt::format(
              "output directory '{}' was written by another command while this one started; "
              "run it again",
              out.string()));
      }
      RecordOutput(out, {});
    }
  } catch (const fs::filesystem_error& e) {
    throw std::runtime_error(fmt::format("cannot use '{}' as the output directory: {}: {}",
                                         out.string(), e.path1().string(), e.code().message()));
  }
}

void OutputDirectory::Commit() {
  if (committed_) return;
  bool present = false;
  const std::set<std::string> recorded = ReadRecord(dir_, &present);
  std::vector<std::string> add;
  for (const auto& e : Walk(dir_)) {
    if (e.symlink || IsBookkeeping(e.rel) || recorded.count(e.rel) || foreign_at_start_.count(e.rel))
      continue;
    add.push_back(e.rel);
  }
  if (!add.empty() || !present) RecordOutput(dir_, add);
  if (staged_) {
    std::error_code ec;
    if (fs::exists(fs::symlink_status(out_, ec))) {
      if (::syscall(SYS_renameat2, AT_FDCWD, dir_.c_str(), AT_FDCWD, out_.c_str(),
                    RENAME_EXCHANGE) != 0) {
        if (errno != EINVAL && errno != ENOSYS)
          Fail(fmt::format("swap the new output {} in for", dir_.string()), out_,
               std::strerror(errno));
        // No atomic exchange on this file system: two renames (a kill between them leaves the
        // old output beside, as .NAME.softmpc-old-*).
        std::string old = out_.parent_path() / ("." + out_.filename().string() + ".softmpc-old-XXXXXX");
        if (::mkdtemp(old.data()) == nullptr || ::rename(out_.c_str(), old.c_str()) != 0 ||
            ::rename(dir_.c_str(), out_.c_str()) != 0)
          Fail(fmt::format("swap the new output {} in for", dir_.string()), out_,
               std::strerror(errno));
        fs::remove_all(dir_, ec);
        dir_ = old;
      }
      // dir_ now holds the old output.
      committed_ = true;
      fs::remove_all(dir_, ec);
      if (ec)
        fmt::print(stderr, "softmpc: the replaced output, now {}, could not be removed: {}\n",
                   dir_.string(), ec.message());
    } else {
      if (::rename(dir_.c_str(), out_.c_str()) != 0)
        Fail(fmt::format("move the new output {} to", dir_.string()), out_, std::strerror(errno));
      committed_ = true;
    }
    dir_ = out_;
  }
  committed_ = true;
}

OutputDirectory::~OutputDirectory() {
  if (staged_ && !committed_) {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
}

StagedRewrite::StagedRewrite(const fs::path& dir, const std::set<std::string>& copied) {
  std::error_code ec;
  fs::path abs = fs::weakly_canonical(fs::absolute(dir), ec);
  if (ec || abs.empty()) abs = fs::absolute(dir).lexically_normal();
  if (abs.filename().empty()) abs = abs.parent_path();
  dir_ = abs;
  const fs::path parent = abs.parent_path();
  const std::string prefix = "." + abs.filename().string() + ".softmpc-rewrite-";
  // A killed rewrite's leftovers (the caller holds the lock: no other rewrite is running).
  for (auto it = fs::directory_iterator(parent, ec); !ec && it != fs::end(it); it.increment(ec))
    if (it->path().filename().string().rfind(prefix, 0) == 0) fs::remove_all(it->path(), ec);
  ec.clear();
  if (Within(Canonical(fs::current_path(ec)), abs) || abs == abs.root_path()) return;
  std::string name = (parent / (prefix + "XXXXXX")).string();
  if (::mkdtemp(name.data()) == nullptr) return;  // cannot stage: rewrite in place
  stage_ = name;
  bool ok = true;
  for (auto it = fs::recursive_directory_iterator(abs, ec); ok && !ec && it != fs::end(it);
       it.increment(ec)) {
    const fs::path rel = it->path().lexically_relative(abs);
    const fs::path to = stage_ / rel;
    const std::string top = rel.begin()->string();
    std::error_code e;
    const fs::file_status st = it->symlink_status(e);
    if (fs::is_symlink(st)) {
      fs::copy_symlink(it->path(), to, e);
    } else if (fs::is_directory(st)) {
      fs::create_directory(to, e);
    } else if (fs::is_regular_file(st)) {
      if (copied.count(top) || rel == kOutputRecord)
        fs::copy_file(it->path(), to, e);
      else
        fs::create_hard_link(it->path(), to, e);
    } else {
      ok = false;
    }
    ok = ok && !e;
  }
  if (!ok || ec) {
    fs::remove_all(stage_, ec);
    stage_.clear();
  }
}

void StagedRewrite::Commit() {
  if (committed_) return;
  committed_ = true;
  if (stage_.empty()) return;
  std::error_code ec;
  if (::syscall(SYS_renameat2, AT_FDCWD, stage_.c_str(), AT_FDCWD, dir_.c_str(),
                RENAME_EXCHANGE) != 0) {
    if (errno != EINVAL && errno != ENOSYS) {
      const std::string why = std::strerror(errno);
      fs::remove_all(stage_, ec);
      Fail("swap the rewritten files in for", dir_, why);
    }
    // No atomic exchange on this file system: two renames (a kill between them leaves the old
    // files beside, as .NAME.softmpc-rewrite-old-*).
    std::string old = (dir_.parent_path() / ("." + dir_.filename().string() +
                                             ".softmpc-rewrite-old-XXXXXX")).string();
    if (::mkdtemp(old.data()) == nullptr || ::rename(dir_.c_str(), old.c_str()) != 0 ||
        ::rename(stage_.c_str(), dir_.c_str()) != 0) {
      const std::string why = std::strerror(errno);
      Fail("swap the rewritten files in for", dir_, why);
    }
    stage_ = old;
  }
  fs::remove_all(stage_, ec);  // now the old files
}

StagedRewrite::~StagedRewrite() {
  if (!committed_ && !stage_.empty()) {
    std::error_code ec;
    fs::remove_all(stage_, ec);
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
