#include "experiments/suite_runner.h"

#include <fmt/core.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "experiments/output.h"

namespace softmpc {

namespace fs = std::filesystem;
using nlohmann::json;

bool SuiteRunOptions::IsValid(std::string* why) const {
  if (jobs < 1) {
    *why = "jobs must be >= 1";
    return false;
  }
  if (shard_count < 1 || shard_index < 1 || shard_index > shard_count) {
    *why = fmt::format("shard {}/{} is not k/n with 1 <= k <= n", shard_index, shard_count);
    return false;
  }
  return true;
}

void ParseShard(const std::string& text, int* k, int* n) {
  const auto slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    std::size_t used = 0;
    *k = std::stoi(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("");
    const std::string rest = text.substr(slash + 1);
    *n = std::stoi(rest, &used);
    if (used != rest.size()) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument(fmt::format("--shard '{}': expected k/n, e.g. 2/8", text));
  }
  if (*n < 1 || *k < 1 || *k > *n) {
    throw std::invalid_argument(fmt::format("--shard '{}': need 1 <= k <= n", text));
  }
}

json SuiteManifest(const std::string& name, const std::string& source,
                   const std::vector<RunSpec>& runs) {
  json list = json::array();
  for (const auto& r : runs) {
    list.push_back({{"index", r.index},
                    {"id", r.id},
                    {"scenario", r.scenario.name},
                    {"controller", r.scenario.controller.name},
                    {"plant", r.scenario.plant.name},
                    {"seed", r.scenario.seed}});
  }
  return json{{"suite", name}, {"source", source}, {"runs", list}};
}

namespace {

std::string Clock(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  return s >= 3600 ? fmt::format("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
                   : fmt::format("{}:{:02}", s / 60, s % 60);
}

json MetricsToJson(const RunMetrics& m) {
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  return json{{"samples", m.samples},
              {"rmse_m", num(m.rmse_m)},
              {"max_err_m", num(m.max_err_m)},
              {"rmse_plane_m", num(m.rmse_plane_m)},
              {"max_err_plane_m", num(m.max_err_plane_m)},
              {"mean_lag_s", num(m.mean_lag_s)},
              {"min_clearance_m", num(m.min_clearance_m)},
              {"obstacle_hits", m.obstacle_hits},
              {"contacts", m.contacts},
              {"limit_violations", m.limit_violations},
              {"solve_ms_p50", num(m.solve_ms_p50)},
              {"solve_ms_p99", num(m.solve_ms_p99)},
              {"solve_ms_max", num(m.solve_ms_max)},
              {"deadline_misses", m.deadline_misses},
              {"fallbacks", m.fallbacks},
              {"corner_overshoot_m", num(m.corner_overshoot_m)},
              {"path_ratio", num(m.path_ratio)}};
}

bool IsFinishedRun(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / "meta.json", ec) && fs::is_regular_file(dir / "log.csv", ec);
}

json WithoutShard(json manifest) {
  manifest.erase("shard");
  return manifest;
}

}  // namespace

RunMetrics RunOne(const RunSpec& run, const ComponentFactory& factory, const fs::path& out) {
  RunComponents c = factory(run.scenario);
  const RunResult result = RunClosedLoop(run.scenario, c);
  const RunMetrics metrics =
      ComputeMetrics(result.log, MetricsOptionsFor(run.scenario, c.p_max_pa));

  json meta{{"run_id", run.id},
            {"index", run.index},
            {"scenario", ScenarioToJson(run.scenario)},
            {"seed", run.scenario.seed},
            {"p_max_Pa", c.p_max_pa},
            {"plant", c.plant->name()},
            {"controller", c.controller->name()},
            {"estimator", c.estimator->name()},
            {"plant_status", result.plant_status},
            {"end_time_s", result.end_time_s},
            {"rows", result.log.rows.size()},
            {"log_columns", LogColumns(result.log.nq, result.log.num_chambers)},
            {"build", BuildInfo()},
            {"components", c.versions}};

  const fs::path runs = out / "runs";
  const fs::path tmp = runs / (".tmp-" + run.id);
  const fs::path final_dir = runs / run.id;
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp);
  WriteFileAtomic(tmp / "log.csv", FormatLogCsv(result.log));
  WriteFileAtomic(tmp / "metrics.json", FormatJson(MetricsToJson(metrics)));
  WriteFileAtomic(tmp / "meta.json", FormatJson(meta));
  fs::remove_all(final_dir, ec);
  fs::rename(tmp, final_dir);
  return metrics;
}

SuiteRunSummary RunSuite(const json& manifest_all, const std::vector<RunSpec>& all_runs,
                         const ComponentFactory& factory, const fs::path& out,
                         const SuiteRunOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  const std::vector<RunSpec> runs = ShardOf(all_runs, options.shard_index, options.shard_count);
  json manifest = manifest_all;
  if (options.shard_count > 1)
    manifest["shard"] = fmt::format("{}/{}", options.shard_index, options.shard_count);

  // Validate before any output: every run's components must build.
  if (options.validate_components) {
    for (const auto& r : runs) (void)factory(r.scenario);
  }

  std::error_code ec;
  const bool exists = fs::exists(out, ec);
  const bool nonempty = exists && fs::is_directory(out, ec) && !fs::is_empty(out, ec);
  if (exists && !fs::is_directory(out, ec)) {
    throw std::runtime_error(
        fmt::format("output '{}' exists and is not a directory", out.string()));
  }
  if (nonempty) {
    switch (options.existing) {
      case ExistingOutput::kRefuse:
        throw std::runtime_error(
            fmt::format("output directory '{}' already exists; use --force to overwrite it or "
                        "--resume to continue it",
                        out.string()));
      case ExistingOutput::kOverwrite:
        fs::remove_all(out);
        break;
      case ExistingOutput::kResume: {
        const fs::path mf = out / "suite.json";
        if (!fs::exists(mf)) {
          throw std::runtime_error(fmt::format("cannot resume '{}': no suite.json", out.string()));
        }
        if (json::parse(ReadFile(mf)) != manifest) {
          throw std::runtime_error(fmt::format(
              "cannot resume '{}': it holds a different suite or shard (suite.json differs)",
              out.string()));
        }
        break;
      }
    }
  }
  fs::create_directories(out / "runs");
  WriteFileAtomic(out / "suite.json", FormatJson(manifest));
  // Leftovers of an interrupted run are discarded.
  for (const auto& entry : fs::directory_iterator(out / "runs")) {
    if (entry.path().filename().string().rfind(".tmp-", 0) == 0) fs::remove_all(entry.path(), ec);
  }

  SuiteRunSummary summary;
  summary.total = static_cast<int>(runs.size());
  std::vector<const RunSpec*> todo;
  for (const auto& r : runs) {
    if (IsFinishedRun(out / "runs" / r.id)) {
      ++summary.skipped;
    } else {
      todo.push_back(&r);
    }
  }
  if (!options.quiet && summary.skipped > 0) {
    fmt::print(stderr, "softmpc: resuming: {} of {} runs already finished\n", summary.skipped,
               summary.total);
  }

  std::mutex mutex;
  const auto start = std::chrono::steady_clock::now();
  int done = 0;
  // Bookkeeping of one finished run (under the mutex in thread mode).
  auto finished = [&](const RunSpec& run, const std::string& error) {
    ++done;
    if (error.empty()) {
      ++summary.completed;
      std::error_code ec2;
      fs::remove(out / "failed" / (run.id + ".txt"), ec2);
    } else {
      ++summary.failed;
      fs::create_directories(out / "failed");
      WriteFileAtomic(out / "failed" / (run.id + ".txt"), error + "\n");
      fmt::print(stderr, "softmpc: run {} failed: {}\n", run.id, error);
    }
    if (!options.quiet) {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double eta = elapsed / done * static_cast<double>(todo.size() - done);
      fmt::print(stderr, "softmpc: [{}/{}] {} {}; elapsed {}, ETA {}\n", summary.skipped + done,
                 summary.total, run.id, error.empty() ? "done" : "FAILED", Clock(elapsed),
                 Clock(eta));
    }
  };

  if (options.processes) {
    const fs::path errors = out / "runs" / ".tmp-errors";
    fs::create_directories(errors);
    std::map<pid_t, const RunSpec*> running;
    std::size_t next = 0;
    const pid_t parent = ::getpid();
    while (next < todo.size() || !running.empty()) {
      while (static_cast<int>(running.size()) < options.jobs && next < todo.size()) {
        const RunSpec* run = todo[next++];
        std::fflush(nullptr);
        const pid_t pid = ::fork();
        if (pid < 0) throw std::runtime_error("fork failed");
        if (pid == 0) {
          ::prctl(PR_SET_PDEATHSIG, SIGKILL);
          if (::getppid() != parent) ::_exit(1);
          int code = 0;
          try {
            RunOne(*run, factory, out);
          } catch (const std::exception& e) {
            try {
              WriteFileAtomic(errors / (run->id + ".txt"), e.what());
            } catch (...) {
            }
            code = 1;
          }
          ::_exit(code);
        }
        running[pid] = run;
      }
      int status = 0;
      const pid_t pid = ::waitpid(-1, &status, 0);
      if (pid < 0) break;
      const auto it = running.find(pid);
      if (it == running.end()) continue;
      const RunSpec& run = *it->second;
      running.erase(it);
      std::string error;
      if (WIFSIGNALED(status)) {
        error = fmt::format("worker process killed by signal {}", WTERMSIG(status));
      } else if (WEXITSTATUS(status) != 0) {
        std::error_code ec2;
        const fs::path ef = errors / (run.id + ".txt");
        error = fs::exists(ef, ec2)
                    ? ReadFile(ef)
                    : fmt::format("worker exited with status {}", WEXITSTATUS(status));
        fs::remove(ef, ec2);
      } else if (!IsFinishedRun(out / "runs" / run.id)) {
        error = "worker finished without writing its run";
      }
      finished(run, error);
    }
    fs::remove_all(errors, ec);
    return summary;
  }

  std::atomic<std::size_t> next{0};
  auto worker = [&]() {
    for (;;) {
      const std::size_t i = next++;
      if (i >= todo.size()) return;
      const RunSpec& run = *todo[i];
      std::string error;
      try {
        RunOne(run, factory, out);
      } catch (const std::exception& e) {
        error = e.what();
      }
      std::lock_guard<std::mutex> lock(mutex);
      finished(run, error);
    }
  };
  const int threads = std::min<int>(options.jobs, std::max<std::size_t>(1, todo.size()));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  return summary;
}

void MergeShards(const std::vector<fs::path>& shards, const fs::path& out, bool overwrite) {
  if (shards.empty()) throw std::runtime_error("merge: no shard directories given");
  json manifest;
  std::set<std::string> marks;
  for (const auto& dir : shards) {
    const fs::path mf = dir / "suite.json";
    if (!fs::exists(mf))
      throw std::runtime_error(fmt::format("merge: '{}' has no suite.json", dir.string()));
    const json m = json::parse(ReadFile(mf));
    if (manifest.is_null()) {
      manifest = WithoutShard(m);
    } else if (WithoutShard(m) != manifest) {
      throw std::runtime_error(
          fmt::format("merge: '{}' belongs to a different suite", dir.string()));
    }
    const std::string mark = m.value("shard", std::string("1/1"));
    if (!marks.insert(mark).second)
      throw std::runtime_error(fmt::format("merge: shard {} given twice", mark));
  }
  // Every run of the suite exactly once.
  std::vector<std::pair<std::string, fs::path>> sources;
  for (const auto& run : manifest["runs"]) {
    const std::string id = run["id"].get<std::string>();
    std::vector<fs::path> found;
    for (const auto& dir : shards) {
      if (IsFinishedRun(dir / "runs" / id)) found.push_back(dir / "runs" / id);
    }
    if (found.empty())
      throw std::runtime_error(fmt::format("merge: run '{}' is missing from every shard", id));
    if (found.size() > 1) {
      throw std::runtime_error(fmt::format("merge: run '{}' is in more than one shard ({} and {})",
                                           id, found[0].string(), found[1].string()));
    }
    sources.emplace_back(id, found[0]);
  }
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_empty(out, ec)) {
    if (!overwrite) {
      throw std::runtime_error(fmt::format(
          "output directory '{}' already exists; use --force to overwrite it", out.string()));
    }
    fs::remove_all(out);
  }
  const fs::path tmp = out.string() + ".tmp-merge";
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp / "runs");
  for (const auto& [id, src] : sources)
    fs::copy(src, tmp / "runs" / id, fs::copy_options::recursive);
  WriteFileAtomic(tmp / "suite.json", FormatJson(manifest));
  fs::remove_all(out, ec);
  fs::rename(tmp, out);
}

}  // namespace softmpc
