// Running many runs: in parallel on one machine (--jobs), as a deterministic slice of a large
// suite (--shard k/n), resumable, and merged back into exactly what one unsharded run gives.
//
// Output directory layout:
//   OUT/suite.json             the suite: name, source, every run of the unsharded suite
//                              (index, id, scenario, controller, plant, seed), plus
//                              "shard": "k/n" when this directory holds one shard
//   OUT/runs/<id>/log.csv      the time series (schema in run_log.h)
//   OUT/runs/<id>/meta.json    resolved scenario, seed, p_max, git revision, versions
//   OUT/runs/<id>/metrics.json metrics of the run (metrics.h)
//   OUT/failed/<id>.txt        why a run failed (absent when it succeeded)
// A run whose plant failed (e.g. CVODE integrator failure) is written like any other, up to the
// failure, with plant_status in meta.json; the summary counts it (plant_failures) and the
// commands exit non-zero.
//   OUT/.softmpc-output        softmpc's record of what it wrote (output.h); OUT/.softmpc.lock
//                              is locked by the command writing OUT (one at a time)
// --force replaces OUT only if softmpc's record lists everything in it and it holds no input
// of the command (CheckReplaceable); the new output is written beside OUT and swapped in when
// complete (OutputDirectory), so a failed or killed command leaves the old one. --resume and
// merge compare the suite's runs by id and resolved-scenario hash (scenario_hash, which covers
// every file a run reads), not by the path the suite was read from, and check every kept run's
// meta.json against it; both refuse symlinks inside output and shard directories.
// Runs execute in forked worker processes by default (SuiteRunOptions::processes), threads
// otherwise. A run directory is assembled as OUT/runs/.tmp-<id> and renamed when complete, so
// OUT/runs/<id> exists only for finished runs; --resume skips them.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "experiments/cancellation.h"
#include "experiments/metrics.h"
#include "experiments/output.h"
#include "experiments/runner.h"
#include "experiments/scenario.h"
#include "experiments/work_limits.h"

namespace softmpc {

struct SuiteRunOptions {
  int jobs = 1;
  int shard_index = 1;  ///< k of --shard k/n (1-based)
  int shard_count = 1;  ///< n
  ExistingOutput existing = ExistingOutput::kRefuse;
  bool quiet = false;
  /// Each run in its own forked worker process (up to `jobs` at once) rather than a thread:
  /// Ipopt's MUMPS is not thread-safe, and a run that crashes only fails itself. Workers die
  /// with the suite process (PR_SET_PDEATHSIG), so a killed suite leaves no run behind.
  bool processes = true;
  /// Build the components of every configuration (runs differing only in the seed share one)
  /// once before any output.
  bool validate_components = true;
  /// Called in this process with every run of the shard (those a resume skips included) once
  /// they have passed the checks and before any output; the Python module's progress counts
  /// their control steps here (validation builds one run per configuration, so it cannot).
  std::function<void(const std::vector<RunSpec>& runs)> on_validated;
  /// The output of `softmpc run` (one scenario as a one-run suite): messages speak of the run and
  /// its scenario, not of a suite.
  bool single_run = false;
  WorkLimits limits;  ///< every run of the shard is checked against them before any output
  /// The loop each run runs (empty: RunClosedLoop).
  RunLoop loop;
  bool IsValid(std::string* why) const;
};

struct SuiteRunSummary {
  int total = 0;      ///< runs in this shard
  int skipped = 0;    ///< already finished (resume)
  int completed = 0;  ///< run now
  int failed = 0;
  /// Finished runs (now or before a resume) whose plant failed or that ended early; their
  /// directories are written (the log up to the failure) but the suite is not a success.
  int plant_failures = 0;
  std::vector<std::string> plant_failure_runs;  ///< "id: why"
};

/// Why the finished run in `run_dir` is not a complete run ("" if it is): the plant's status
/// in meta.json is not "ok" or its end time is short of the scenario's duration.
std::string PlantProblem(const std::filesystem::path& run_dir);

/// The runs and their identity, as stored in suite.json.
nlohmann::json SuiteManifest(const std::string& name, const std::string& source,
                             const std::vector<RunSpec>& all_runs);

/// What RunSuite throws when a stop was requested (Ctrl-C; experiments/cancellation.h): the
/// running workers were ended and reaped and no half-written run is left. With the output
/// written in place (a new directory, or --resume) the `finished` runs stay in `out` and
/// --resume continues; with --force (staged beside) nothing was replaced (`kept` false).
struct SuiteInterrupted : Cancelled {
  SuiteInterrupted(std::filesystem::path out, int finished, int total, bool kept);
  std::filesystem::path out;
  int finished = 0;  ///< runs of this shard finished (before a resume and now)
  int total = 0;     ///< runs in this shard
  bool kept = false;
};

/// Called with the directory being written, once the runs are done and before it becomes OUT
/// (the report goes there, so that it is swapped in with the runs).
using SuiteFinisher =
    std::function<void(const std::filesystem::path& dir, const SuiteRunSummary& summary)>;

/// Runs `runs` (all of the suite; this shard's slice is taken here) into `out`. Validation
/// (components of every run) happens before anything is written. Throws ConfigError on bad
/// configuration, std::runtime_error on an output directory that exists (kRefuse), does not
/// match (kResume), is not only softmpc's or holds an input (kOverwrite), is in use by another
/// command, or cannot be written (naming the path and why).
SuiteRunSummary RunSuite(const nlohmann::json& manifest, const std::vector<RunSpec>& runs,
                         const ComponentFactory& factory, const std::filesystem::path& out,
                         const SuiteRunOptions& options, const SuiteFinisher& finish = {});

/// One run into OUT/runs/<id> (atomically); returns its metrics.
RunMetrics RunOne(const RunSpec& run, const ComponentFactory& factory,
                  const std::filesystem::path& out, const RunLoop& loop = {});

/// Combines shard directories into `out` (which must not exist unless overwrite): checks that
/// they come from the same suite, that no run is missing or duplicated, copies the runs and
/// writes suite.json without the shard mark, all in a new directory beside `out` swapped in
/// when complete (after `finish`, e.g. the report, has written into it). Shards holding
/// symlinks are refused. Throws std::runtime_error naming the problem.
void MergeShards(const std::vector<std::filesystem::path>& shards, const std::filesystem::path& out,
                 bool overwrite,
                 const std::function<void(const std::filesystem::path& dir)>& finish = {});

/// Parses "k/n" (1 ≤ k ≤ n); throws std::invalid_argument.
void ParseShard(const std::string& text, int* k, int* n);

}  // namespace softmpc
