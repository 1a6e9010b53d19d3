// Files that cannot be lost or mixed up: every file is written to a temporary name in its
// directory and renamed into place when complete.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

namespace softmpc {

/// Writes `content` to `path` through `path.tmp-<pid>-<n>` and a rename.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& content);
std::string ReadFile(const std::filesystem::path& path);
/// JSON with 2-space indentation and a final newline (stable across runs).
std::string FormatJson(const nlohmann::json& j);

/// What a command does with an existing, non-empty output directory.
enum class ExistingOutput { kRefuse, kOverwrite, kResume };

/// softmpc's record of what it wrote in an output directory, OUT/.softmpc-output: the line
/// "softmpc-output 1", then one path per line relative to OUT ('/'-separated, a directory with
/// a trailing '/'), appended as softmpc writes. OUT/.softmpc.lock is the lock file (OutputLock).
inline constexpr const char* kOutputRecord = ".softmpc-output";
inline constexpr const char* kOutputLock = ".softmpc.lock";

/// True if `dir` holds softmpc's record (kOutputRecord). A meta.json or suite.json alone does
/// not make a directory softmpc's.
bool IsSoftmpcOutput(const std::filesystem::path& dir);

/// The entries of `dir` (relative paths as in the record) that softmpc's record does not list:
/// the user's files. Symlinks are always listed (softmpc writes none). Leftovers of an
/// interrupted softmpc write inside a recorded directory (".tmp-*", "*.tmp-<pid>-<n>") count as
/// softmpc's. At most `max` entries.
std::vector<std::string> ForeignEntries(const std::filesystem::path& dir, std::size_t max = 10);

/// Appends `entries` (relative to `dir`) to dir's record.
void RecordOutput(const std::filesystem::path& dir, const std::vector<std::string>& entries);

/// Every entry under `dir` (relative, directories with '/'), not following symlinks.
std::vector<std::string> TreeEntries(const std::filesystem::path& dir);

/// Throws std::runtime_error naming the first symlinks found under `dir` (not `dir` itself);
/// `what` starts the message (e.g. "cannot resume 'OUT'").
void RefuseSymlinks(const std::filesystem::path& dir, const std::string& what);

/// Throws std::runtime_error (naming `dir` and the reason) unless `dir` may be deleted and
/// rewritten by --force: it must not exist, or be a softmpc output directory (IsSoftmpcOutput)
/// holding nothing softmpc did not write (ForeignEntries, named) and none of `inputs` (the
/// files the command reads), and not be `/`, $HOME, the working directory or one of its
/// parents.
void CheckReplaceable(const std::filesystem::path& dir,
                      const std::vector<std::filesystem::path>& inputs = {});

/// An exclusive flock(2) on DIR/.softmpc.lock, held while the object lives; throws
/// std::runtime_error ("in use by another softmpc command") if another process holds it.
class OutputLock {
 public:
  /// In a forked child (a suite's worker): closes its copies of the locks this process holds,
  /// so that a worker outliving a killed suite does not keep its output locked.
  static void CloseInChild();
  OutputLock() = default;
  explicit OutputLock(const std::filesystem::path& dir);
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(OutputLock&& o) noexcept;
  ~OutputLock();

 private:
  int fd_ = -1;
};

/// An output directory as one command writes it. A new (absent or empty) directory is written
/// in place (so an interrupted command can be resumed), as is one resumed; one replaced by
/// --force (and every merge) is written as a sibling .NAME.softmpc-new-XXXXXX and swapped in
/// by Commit() (renameat2 RENAME_EXCHANGE), so a failed or killed command leaves the old
/// output as it was. The directory is locked (OutputLock) for the command's lifetime. Errors
/// are std::runtime_error naming the path and why, never a library's raw text.
class OutputDirectory {
 public:
  OutputDirectory(const std::filesystem::path& out, ExistingOutput existing,
                  const std::vector<std::filesystem::path>& inputs, bool always_stage = false);
  ~OutputDirectory();
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;

  /// Where the command writes.
  const std::filesystem::path& dir() const { return dir_; }
  /// An existing output is continued in place (kResume on a non-empty directory).
  bool resuming() const { return resuming_; }
  /// Records what was written and, when staged, swaps it in for the old output.
  void Commit();

 private:
  std::filesystem::path out_, dir_;
  bool staged_ = false, resuming_ = false, committed_ = false;
  std::set<std::string> foreign_at_start_;
  OutputLock lock_, staged_lock_;
};

/// Rewriting some files of an existing output directory so that a reader (or a kill) sees the
/// old files or the new, never a mixture (`softmpc report` over a finished suite): a sibling
/// .NAME.softmpc-rewrite-XXXXXX holds hard links to every file of `dir` (copies of those under
/// the top-level entries in `copied`, which a writer may truncate in place, e.g. gnuplot's
/// pictures, and of softmpc's record, which RecordOutput appends to); the command writes into
/// dir() with WriteFileAtomic (a rename replaces a link, never the linked file), and Commit()
/// swaps it in for `dir` (renameat2 RENAME_EXCHANGE) and removes the old. The lock file is a
/// hard link too, so a lock on `dir` holds across the swap. Cost: one link per file of `dir`.
/// Where that is not possible (no hard links or atomic exchange on the file system, the working
/// directory inside `dir`, a file type other than file, directory or symlink) dir() is `dir`
/// itself and the files are rewritten in place, as before. The caller holds `dir`'s lock (or
/// owns `dir`); leftovers of a killed rewrite beside `dir` are removed by the next one.
class StagedRewrite {
 public:
  StagedRewrite(const std::filesystem::path& dir, const std::set<std::string>& copied);
  ~StagedRewrite();
  StagedRewrite(const StagedRewrite&) = delete;
  StagedRewrite& operator=(const StagedRewrite&) = delete;
  const std::filesystem::path& dir() const { return stage_.empty() ? dir_ : stage_; }
  bool staged() const { return !stage_.empty(); }
  void Commit();

 private:
  std::filesystem::path dir_, stage_;
  bool committed_ = false;
};

/// `a` and `b` (existing or not) name the same place, or one lies inside the other; compared
/// after making both absolute and resolving the symlinks of their existing parts.
bool PathsOverlap(const std::filesystem::path& a, const std::filesystem::path& b);

/// Build information: git revision at build time, softmpc and library versions.
nlohmann::json BuildInfo();
std::string GitRevision();

}  // namespace softmpc
