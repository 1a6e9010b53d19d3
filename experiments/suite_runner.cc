#include "experiments/suite_runner.h"

#include "experiments/cancellation.h"

#include <fmt/core.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "experiments/faults.h"
#include "experiments/loop_monitor.h"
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
  FileDigests digests;  // the runs' files, each read once
  for (const auto& r : runs) {
    list.push_back({{"index", r.index},
                    {"id", r.id},
                    {"scenario", r.scenario.name},
                    {"controller", r.scenario.controller.name},
                    {"plant", r.scenario.plant.name},
                    {"seed", r.scenario.seed},
                    {"scenario_hash", ScenarioHash(r.scenario, &digests)}});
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
              {"min_arm_clearance_m", num(m.min_arm_clearance_m)},
              {"arm_obstacle_hits", m.arm_obstacle_hits},
              {"rmse_away_m", num(m.rmse_away_m)},
              {"contacts", m.contacts},
              {"limit_violations", m.limit_violations},
              {"solve_ms_p50", num(m.solve_ms_p50)},
              {"solve_ms_p99", num(m.solve_ms_p99)},
              {"solve_ms_max", num(m.solve_ms_max)},
              {"deadline_misses", m.deadline_misses},
              {"fallbacks", m.fallbacks},
              {"capped_solves", m.capped_solves},
              {"overruns", m.overruns},
              {"plant_failures", m.plant_failures},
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

// suite.json, checked for the structure the runner relies on; errors name the file and key.
json ReadManifest(const fs::path& file) {
  json m;
  try {
    m = json::parse(ReadFile(file));
  } catch (const json::parse_error& e) {
    throw std::runtime_error(fmt::format(
        "{}: not valid JSON (at byte {}); was it edited or truncated?", file.string(), e.byte));
  }
  auto bad = [&](const std::string& key, const std::string& why) {
    throw std::runtime_error(fmt::format("{}: '{}': {}", file.string(), key, why));
  };
  if (!m.is_object()) bad("", "expected a JSON object");
  if (!m.contains("suite") || !m["suite"].is_string()) bad("suite", "expected a string");
  if (m.contains("shard") && !m["shard"].is_string()) bad("shard", "expected a string k/n");
  if (!m.contains("runs") || !m["runs"].is_array()) bad("runs", "expected a list of runs");
  std::set<std::string> ids;
  for (std::size_t i = 0; i < m["runs"].size(); ++i) {
    const json& r = m["runs"][i];
    const std::string key = fmt::format("runs[{}]", i);
    if (!r.is_object()) bad(key, "expected an object");
    if (!r.contains("id") || !r["id"].is_string()) bad(key + ".id", "expected a string");
    const std::string id = r["id"].get<std::string>();
    if (!IsValidRunId(id))
      bad(key + ".id", fmt::format("'{}' is not a valid run id (no '/', '..' or leading '.')", id));
    if (!ids.insert(id).second) bad(key + ".id", fmt::format("run '{}' is listed twice", id));
    if (!r.contains("index") || !r["index"].is_number_integer())
      bad(key + ".index", "expected an integer");
    if (r.contains("scenario_hash") && !r["scenario_hash"].is_string())
      bad(key + ".scenario_hash", "expected a string");
  }
  return m;
}

std::string HashOf(const json& run) {
  return run.contains("scenario_hash") ? run["scenario_hash"].get<std::string>() : "(none)";
}

// Why `a` (from `where_a`) and `b` are not the same suite, or "" if they are: the suite's name
// and its runs (index, id, resolved-scenario hash) must agree; the path the suite was read
// from does not matter. Runs whose scenario differs are named.
std::string ManifestDifference(const json& a, const json& b, const std::string& where_a,
                               const std::string& where_b) {
  if (a["suite"] != b["suite"]) {
    return fmt::format("{} holds suite '{}', {} suite '{}'", where_a, a["suite"].get<std::string>(),
                       where_b, b["suite"].get<std::string>());
  }
  const json& ra = a["runs"];
  const json& rb = b["runs"];
  std::vector<std::string> changed;
  bool same_runs = ra.size() == rb.size();
  for (std::size_t i = 0; same_runs && i < ra.size(); ++i) {
    same_runs = ra[i]["id"] == rb[i]["id"] && ra[i]["index"] == rb[i]["index"];
    if (same_runs && HashOf(ra[i]) != HashOf(rb[i])) changed.push_back(ra[i]["id"]);
  }
  if (!same_runs) {
    return fmt::format("{} lists {} runs, {} {} runs, not the same ids in the same order", where_a,
                       ra.size(), where_b, rb.size());
  }
  if (!changed.empty()) {
    const bool unhashed = std::any_of(ra.begin(), ra.end(),
                                      [](const json& r) { return !r.contains("scenario_hash"); });
    if (unhashed) {
      return fmt::format(
          "{} has no scenario_hash (written by an older softmpc): what was run cannot be "
          "checked; rerun the suite with --force into this directory or use another --out",
          where_a);
    }
    std::string list;
    for (std::size_t i = 0; i < changed.size() && i < 10; ++i) list += (i ? ", " : "") + changed[i];
    if (changed.size() > 10) list += fmt::format(" and {} more", changed.size() - 10);
    return fmt::format(
        "the resolved scenario (scenario_hash) differs between {} and {} for {} run(s): {}",
        where_a, where_b, changed.size(), list);
  }
  return "";
}

}  // namespace

std::string PlantProblem(const fs::path& run_dir) {
  json meta;
  try {
    meta = json::parse(ReadFile(run_dir / "meta.json"));
  } catch (const std::exception&) {
    return "meta.json is unreadable";
  }
  if (!meta.is_object()) return "meta.json is not an object";
  const json status = meta.value("plant_status", json("ok"));
  const double end = meta.value("end_time_s", json(0.0)).is_number()
                         ? meta.value("end_time_s", json(0.0)).get<double>()
                         : 0.0;
  const json duration = meta.value("duration_s", json());
  const std::string where = duration.is_number() ? fmt::format(" at t = {:.4g} s of {:.4g} s", end,
                                                               duration.get<double>())
                                                 : fmt::format(" at t = {:.4g} s", end);
  if (!status.is_string()) return "plant_status is not a string";
  if (status.get<std::string>() != "ok") return "plant " + status.get<std::string>() + where;
  // K = round(duration / T) steps end within half a period of the duration.
  double rate = 0;
  if (meta.contains("scenario") && meta["scenario"].is_object() &&
      meta["scenario"].contains("controller") && meta["scenario"]["controller"].is_object()) {
    const json r = meta["scenario"]["controller"].value("rate_hz", json());
    if (r.is_number()) rate = r.get<double>();
  }
  const double slack = rate > 0 ? 0.5 / rate : 0;
  if (duration.is_number() && end < duration.get<double>() - slack - 1e-9)
    return "ended early" + where;
  return "";
}

RunMetrics RunOne(const RunSpec& run, const ComponentFactory& factory, const fs::path& out,
                  const RunLoop& loop) {
  RunComponents c = factory(run.scenario);
  const RunResult result = loop ? loop(run.scenario, c) : RunClosedLoop(run.scenario, c);
  RunMetrics metrics = ComputeMetrics(result.log, MetricsOptionsFor(run.scenario, c.p_max_pa));
  metrics.plant_failures = result.plant_status == "ok" ? 0 : 1;

  json meta{{"run_id", run.id},
            {"index", run.index},
            {"scenario_hash", ScenarioHash(run.scenario)},
            {"scenario", ScenarioToJson(run.scenario)},
            {"seed", run.scenario.seed},
            {"p_max_Pa", c.p_max_pa},
            {"plant", c.plant->name()},
            {"controller", c.controller->name()},
            {"solver", c.controller->solver()},
            {"estimator", c.estimator->name()},
            {"plant_status", result.plant_status},
            {"end_time_s", result.end_time_s},
            {"duration_s", run.scenario.duration_s},
            {"rows", result.log.rows.size()},
            {"log_columns", LogColumns(result.log.nq, result.log.num_chambers)},
            {"build", BuildInfo()},
            {"components", c.versions}};
  const FaultDetections detected =
      AccountDetections(run.scenario.faults, run.scenario.control_period_s(), result.detections,
                        result.detection_chambers);
  if (!result.detections.empty()) {
    json d = json::object();
    for (int b = 0; b < detection::kCount; ++b) d[detection::Name(b)] = detected.per_detector[b];
    d["false_detections"] = detected.false_detections;
    meta["detections"] = d;
  }
  if (!run.scenario.faults.empty()) {
    json faults = json::array();
    for (std::size_t i = 0; i < run.scenario.faults.size(); ++i) {
      faults.push_back({{"type", FaultTypeName(run.scenario.faults[i].type)},
                        {"active_steps",
                         i < result.fault_active_steps.size() ? result.fault_active_steps[i] : 0},
                        {"detected_steps", detected.detected_steps[i]}});
    }
    meta["faults"] = faults;
  }
  for (const auto& [key, value] : result.extra_meta.items()) meta[key] = value;

  const fs::path runs = out / "runs";
  const fs::path tmp = runs / (".tmp-" + run.id);
  const fs::path final_dir = runs / run.id;
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp);
  WriteFileAtomic(tmp / "log.csv", FormatLogCsv(result.log));
  WriteFileAtomic(tmp / "metrics.json", FormatJson(MetricsToJson(metrics)));
  WriteFileAtomic(tmp / "meta.json", FormatJson(meta));
  for (const auto& [name, content] : result.extra_files) WriteFileAtomic(tmp / name, content);
  fs::remove_all(final_dir, ec);
  fs::rename(tmp, final_dir);
  return metrics;
}

namespace {

// Warns of runs beyond the work limits (they run anyway) and builds each configuration's
// components, so a bad configuration throws before anything is written.
void ValidateRuns(const std::vector<RunSpec>& runs, const ComponentFactory& factory,
                  const SuiteRunOptions& options) {
  if (!options.quiet && runs.size() >= 10000)
    fmt::print(stderr, "softmpc: checking the work limits and components of {} runs before the "
                       "first starts\n", runs.size());
  for (const auto& r : runs) {
    const WorkEstimate e = CheckWork(r.id, r.scenario, options.limits);
    if (!e.exceeded.empty() && !options.quiet) {
      fmt::print(stderr,
                 "softmpc: run {} exceeds the work limits ({}), running it anyway "
                 "(--allow-large): {}\n",
                 r.id, e.exceeded, e.Describe());
    }
  }
  if (options.validate_components) {
    // Components are built once per configuration: runs that differ only in their seed (a
    // suite's seeds) share one check (building them per run was most of a 1e5-seed suite's
    // minute before its first run).
    std::set<std::string> checked;
    for (const auto& r : runs) {
      json doc = ScenarioToJson(r.scenario);
      doc.erase("seed");
      if (checked.insert(doc.dump()).second) (void)factory(r.scenario);
    }
  }
}

// The manifest stored in `out` when it is the same suite and shard as `manifest`; it stays
// (it may name the suite by another path). Throws std::runtime_error saying why not, of the run
// and its scenario for `softmpc run`'s output (single_run), else of the suite.
json ResumableManifest(const fs::path& dir, const json& manifest, const fs::path& out,
                       bool single_run) {
  const fs::path mf = dir / "suite.json";
  if (!fs::exists(mf)) {
    throw std::runtime_error(fmt::format("cannot resume '{}': no suite.json", out.string()));
  }
  const json stored = ReadManifest(mf);
  if (stored.value("shard", std::string("1/1")) != manifest.value("shard", std::string("1/1")))
    throw std::runtime_error(fmt::format("cannot resume '{}': it holds shard {}, not {}",
                                         out.string(), stored.value("shard", std::string("1/1")),
                                         manifest.value("shard", std::string("1/1"))));
  const std::string diff =
      ManifestDifference(stored, manifest, mf.string(), "this command's suite");
  if (diff.empty()) return stored;
  if (single_run && stored["runs"].size() == 1 && manifest["runs"].size() == 1) {
    const std::string was = stored["runs"][0].value("id", std::string("?"));
    const std::string now = manifest["runs"][0].value("id", std::string("?"));
    throw std::runtime_error(fmt::format(
        "cannot resume '{}': its run {} was made with another scenario than this command's{}: "
        "the scenario file or its --seed, --set, --plant or --duration differ from the "
        "interrupted run's (scenario_hash in {}); give the options it was started with, replace "
        "it with --force, or use another --out",
        out.string(), was, now == was ? "" : fmt::format(" (run {})", now), mf.string()));
  }
  throw std::runtime_error(fmt::format(
      "cannot resume '{}': {} (the suite file or its --set, --plant or --duration differ from the "
      "interrupted suite's); give the options it was started with, replace it with --force, or "
      "use another --out",
      out.string(), diff));
}

// Writes suite.json into `dir` (the stored one when resuming, after checking it is the same
// suite) and discards the leftovers of an interrupted run.
void PrepareOutput(const fs::path& dir, const fs::path& out, json manifest, bool resuming,
                   bool single_run) {
  if (resuming) manifest = ResumableManifest(dir, manifest, out, single_run);
  fs::create_directories(dir / "runs");
  std::error_code ec;
  // A command killed while it wrote suite.json leaves its temporary (WriteFileAtomic's
  // suite.json.tmp-<pid>-<n>); this one holds the output's lock, so none is being written.
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (entry.path().filename().string().rfind("suite.json.tmp-", 0) == 0)
      fs::remove(entry.path(), ec);
  WriteFileAtomic(dir / "suite.json", FormatJson(manifest));
  RecordOutput(dir, {"runs/", "suite.json"});
  for (const auto& entry : fs::directory_iterator(dir / "runs")) {
    if (entry.path().filename().string().rfind(".tmp-", 0) == 0) fs::remove_all(entry.path(), ec);
  }
}

// The runs still to do; the finished ones (a resume) are counted as skipped in `summary`, with
// their plant failures.
// A kept run must be the run suite.json names (as merge checks): its meta.json scenario_hash
// is the suite's, else the resume is refused before any run starts.
std::vector<const RunSpec*> RunsToDo(const std::vector<RunSpec>& runs, const fs::path& out,
                                     const fs::path& shown, const json& manifest,
                                     SuiteRunSummary* summary) {
  std::map<std::string, json> hashes;
  for (const auto& r : manifest["runs"]) hashes[r["id"].get<std::string>()] = r.value("scenario_hash", json());
  std::vector<const RunSpec*> todo;
  for (const auto& r : runs) {
    if (IsFinishedRun(out / "runs" / r.id)) {
      const json expected = hashes.count(r.id) ? hashes[r.id] : json();
      json meta;
      try {
        meta = json::parse(ReadFile(out / "runs" / r.id / "meta.json"));
      } catch (const std::exception&) {
      }
      const json hash = meta.is_object() ? meta.value("scenario_hash", json()) : json();
      if (hash != expected) {
        throw std::runtime_error(fmt::format(
            "cannot resume '{}': run '{}' in {} was run with another scenario (its meta.json "
            "scenario_hash {}, suite.json says {}); remove that run directory to run it again, or "
            "use --force",
            shown.string(), r.id, (shown / "runs" / r.id).string(),
            hash.is_string() ? hash.get<std::string>() : "missing",
            expected.is_string() ? expected.get<std::string>() : "missing"));
      }
      ++summary->skipped;
      if (const std::string p = PlantProblem(out / "runs" / r.id); !p.empty()) {
        ++summary->plant_failures;
        summary->plant_failure_runs.push_back(r.id + ": " + p);
      }
    } else {
      todo.push_back(&r);
    }
  }
  return todo;
}

// Bookkeeping of finished runs: the summary's counts, OUT/failed/<id>.txt, and (unless quiet)
// a progress line with the elapsed time and the ETA. Not thread-safe: the thread pool calls
// it under a mutex.
class SuiteProgress {
 public:
  SuiteProgress(const fs::path& out, bool quiet, std::size_t todo, SuiteRunSummary* summary)
      : out_(out), quiet_(quiet), todo_(todo), summary_(*summary),
        start_(std::chrono::steady_clock::now()) {}

  // `error` is why the run failed, "" if it finished.
  void Finished(const RunSpec& run, const std::string& error) {
    ++done_;
    std::string plant_problem;
    if (error.empty()) {
      ++summary_.completed;
      std::error_code ec;
      fs::remove(out_ / "failed" / (run.id + ".txt"), ec);
      std::vector<std::string> written{"runs/" + run.id + "/"};
      for (const auto& e : TreeEntries(out_ / "runs" / run.id))
        written.push_back("runs/" + run.id + "/" + e);
      RecordOutput(out_, written);
      plant_problem = PlantProblem(out_ / "runs" / run.id);
      if (!plant_problem.empty()) {
        ++summary_.plant_failures;
        summary_.plant_failure_runs.push_back(run.id + ": " + plant_problem);
        fmt::print(stderr, "softmpc: run {}: {}; its log stops there\n", run.id, plant_problem);
      }
    } else {
      ++summary_.failed;
      fs::create_directories(out_ / "failed");
      RecordOutput(out_, {"failed/", "failed/" + run.id + ".txt"});
      WriteFileAtomic(out_ / "failed" / (run.id + ".txt"), error + "\n");
      fmt::print(stderr, "softmpc: run {} failed: {}\n", run.id, error);
    }
    if (!quiet_) {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
      const double eta = elapsed / done_ * static_cast<double>(todo_ - done_);
      fmt::print(stderr, "softmpc: [{}/{}] {} {}; elapsed {}, ETA {}\n", summary_.skipped + done_,
                 summary_.total, run.id,
                 !error.empty()          ? "FAILED"
                 : plant_problem.empty() ? "done"
                                         : "PLANT FAILED",
                 Clock(elapsed), Clock(eta));
    }
  }

 private:
  const fs::path out_;
  const bool quiet_;
  const std::size_t todo_;  // runs to do in this call
  SuiteRunSummary& summary_;
  const std::chrono::steady_clock::time_point start_;
  int done_ = 0;
};

// Runs `todo` in forked worker processes, up to `jobs` at once; a worker's exception reaches
// the suite through OUT/runs/.tmp-errors/<id>.txt.
void RunInForkPool(const std::vector<const RunSpec*>& todo, const ComponentFactory& factory,
                   const RunLoop& loop, const fs::path& out, int jobs, SuiteProgress& progress) {
  const fs::path errors = out / "runs" / ".tmp-errors";
  fs::create_directories(errors);
  // The workers' error files go with the pool, however it is left (a stop, an exception).
  struct RemoveErrors {
    const fs::path& dir;
    ~RemoveErrors() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } remove_errors{errors};
  std::map<pid_t, const RunSpec*> running;
  // Leaving by an exception (a stop, fork failure, an unwritable failed/ file) kills and reaps
  // the workers still running (the suite process may live on, so PR_SET_PDEATHSIG would not)
  // and removes what they had begun to write (runs/.tmp-<id>).
  struct KillRunning {
    std::map<pid_t, const RunSpec*>& running;
    const fs::path& out;
    ~KillRunning() {
      for (const auto& [pid, run] : running) ::kill(pid, SIGKILL);
      for (const auto& [pid, run] : running) {
        int st = 0;
        while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
        }
        std::error_code ec;
        fs::remove_all(out / "runs" / (".tmp-" + run->id), ec);
      }
    }
  } kill_running{running, out};
  std::size_t next = 0;
  const pid_t parent = ::getpid();
  while (next < todo.size() || !running.empty()) {
    while (static_cast<int>(running.size()) < jobs && next < todo.size()) {
      const RunSpec* run = todo[next++];
      std::fflush(nullptr);
      const pid_t pid = ::fork();
      if (pid < 0) throw std::runtime_error("fork failed");
      if (pid == 0) {
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (::getppid() != parent) ::_exit(1);
        OutputLock::CloseInChild();  // a worker outliving a killed suite must not hold OUT
        int code = 0;
        try {
          RunOne(*run, factory, out, loop);
        } catch (const Cancelled&) {
          ::_exit(kWorkerStoppedExit);  // stopped, not failed: the suite stops too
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
    // Polled, not blocking: a stop request (a SIGINT another thread of this process took, e.g.
    // one of Python's) must end the wait within a few milliseconds.
    pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid == 0) {
      ThrowIfStopRequested();  // KillRunning ends the workers
      struct timespec pause {0, 5'000'000};
      ::nanosleep(&pause, nullptr);
      continue;
    }
    if (pid < 0) {
      // A signal handled without SA_RESTART interrupts the wait: wait again (breaking out
      // here returned with runs unstarted and workers unreaped).
      if (errno == EINTR) {
        ThrowIfStopRequested();  // KillRunning ends the workers
        continue;
      }
      // No child to wait for (e.g. SIGCHLD ignored, so the workers were reaped for us): their
      // exit status is lost; each is judged by whether its run directory was completed.
      const std::string why = std::strerror(errno);
      for (const auto& [lost, run] : running)
        progress.Finished(*run, IsFinishedRun(out / "runs" / run->id)
                                    ? std::string()
                                    : "worker's exit status lost (waitpid: " + why + ")");
      running.clear();
      continue;
    }
    const auto it = running.find(pid);
    if (it == running.end()) {
      ThrowIfStopRequested();
      continue;
    }
    const RunSpec& run = *it->second;
    running.erase(it);  // reaped: KillRunning must not signal its (reusable) pid
    // A worker stopped by a stop request (or ended by a second Ctrl-C) stops the suite; it has
    // not failed, and what it began is removed.
    if ((WIFEXITED(status) && WEXITSTATUS(status) == kWorkerStoppedExit) ||
        (WIFSIGNALED(status) && WTERMSIG(status) == SIGINT)) {
      RequestStop();
      std::error_code ec;
      fs::remove_all(out / "runs" / (".tmp-" + run.id), ec);
      ThrowIfStopRequested();
    }
    std::string error;
    if (WIFSIGNALED(status)) {
      error = fmt::format("worker process killed by signal {}", WTERMSIG(status));
    } else if (WEXITSTATUS(status) != 0) {
      std::error_code ec;
      const fs::path ef = errors / (run.id + ".txt");
      error = fs::exists(ef, ec)
                  ? ReadFile(ef)
                  : fmt::format("worker exited with status {}", WEXITSTATUS(status));
      fs::remove(ef, ec);
    } else if (!IsFinishedRun(out / "runs" / run.id)) {
      error = "worker finished without writing its run";
    }
    progress.Finished(run, error);  // a run that ended as the stop came is counted and kept
    ThrowIfStopRequested();
  }
}

// Runs `todo` on up to `jobs` threads (this one included), each taking the next run.
void RunInThreadPool(const std::vector<const RunSpec*>& todo, const ComponentFactory& factory,
                     const RunLoop& loop, const fs::path& out, int jobs, SuiteProgress& progress) {
  std::mutex mutex;
  std::atomic<std::size_t> next{0};
  auto worker = [&]() {
    for (;;) {
      if (StopRequested()) return;
      const std::size_t i = next++;
      if (i >= todo.size()) return;
      const RunSpec& run = *todo[i];
      std::string error;
      try {
        RunOne(run, factory, out, loop);
      } catch (const Cancelled&) {
        return;  // not a failed run: the suite stops below
      } catch (const std::exception& e) {
        error = e.what();
      }
      std::lock_guard<std::mutex> lock(mutex);
      progress.Finished(run, error);
    }
  };
  const int threads = std::min<int>(jobs, std::max<std::size_t>(1, todo.size()));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  ThrowIfStopRequested();
}

}  // namespace

namespace {

// What a command reads: the suite or scenario file and every file of every run.
std::vector<fs::path> InputsOf(const json& manifest, const std::vector<RunSpec>& runs) {
  std::set<std::string> files;
  if (manifest.contains("source") && manifest["source"].is_string())
    files.insert(manifest["source"].get<std::string>());
  for (const auto& r : runs)
    for (const auto& f : ScenarioFiles(r.scenario)) files.insert(f);
  return {files.begin(), files.end()};
}

// A library's filesystem error as softmpc's: the path and why.
std::runtime_error Named(const fs::filesystem_error& e, const std::string& what) {
  return std::runtime_error(fmt::format("{}: {}{}{}", what, e.path1().string(),
                                        e.path1().empty() ? "" : ": ", e.code().message()));
}

}  // namespace

SuiteInterrupted::SuiteInterrupted(fs::path out_dir, int finished_runs, int total_runs,
                                   bool kept_in_out)
    : Cancelled(kept_in_out
                    ? fmt::format("interrupted: {} of {} runs finished, kept in {}", finished_runs,
                                  total_runs, out_dir.string())
                    : fmt::format("interrupted: nothing replaced, {} is as it was",
                                  out_dir.string())),
      out(std::move(out_dir)),
      finished(finished_runs),
      total(total_runs),
      kept(kept_in_out) {}

SuiteRunSummary RunSuite(const json& manifest_all, const std::vector<RunSpec>& all_runs,
                         const ComponentFactory& factory, const fs::path& out,
                         const SuiteRunOptions& options, const SuiteFinisher& finish) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  const std::vector<RunSpec> runs = ShardOf(all_runs, options.shard_index, options.shard_count);
  json manifest = manifest_all;
  if (options.shard_count > 1)
    manifest["shard"] = fmt::format("{}/{}", options.shard_index, options.shard_count);

  // Validate before any output.
  ValidateRuns(runs, factory, options);
  if (options.on_validated) options.on_validated(runs);
  try {
    OutputDirectory output(out, options.existing, InputsOf(manifest, runs));
    const fs::path& dir = output.dir();
    PrepareOutput(dir, out, manifest, output.resuming(), options.single_run);

    SuiteRunSummary summary;
    summary.total = static_cast<int>(runs.size());
    const std::vector<const RunSpec*> todo =
        RunsToDo(runs, dir, out, ReadManifest(dir / "suite.json"), &summary);
    if (!options.quiet && summary.skipped > 0) {
      fmt::print(stderr, "softmpc: resuming: {} of {} runs already finished\n", summary.skipped,
                 summary.total);
    }
    SuiteProgress progress(dir, options.quiet, todo.size(), &summary);
    try {
      if (options.processes) {
        RunInForkPool(todo, factory, options.loop, dir, options.jobs, progress);
      } else {
        RunInThreadPool(todo, factory, options.loop, dir, options.jobs, progress);
      }
    } catch (const Cancelled&) {
      throw SuiteInterrupted(out, summary.skipped + summary.completed, summary.total,
                             /*kept=*/dir == out);
    }
    if (finish) finish(dir, summary);
    output.Commit();
    return summary;
  } catch (const fs::filesystem_error& e) {
    throw Named(e, fmt::format("cannot write the output directory '{}'", out.string()));
  }
}

void MergeShards(const std::vector<fs::path>& shards, const fs::path& out, bool overwrite,
                 const std::function<void(const fs::path& dir)>& finish) {
  if (shards.empty()) throw std::runtime_error("merge: no shard directories given");
  for (const auto& dir : shards) {
    if (PathsOverlap(dir, out)) {
      throw std::runtime_error(fmt::format(
          "merge: --out '{}' is, contains or lies inside the shard '{}'; choose another directory",
          out.string(), dir.string()));
    }
  }
  json manifest;
  fs::path manifest_file;
  std::set<std::string> marks;
  for (const auto& dir : shards) {
    const fs::path mf = dir / "suite.json";
    if (!fs::exists(mf))
      throw std::runtime_error(fmt::format("merge: '{}' has no suite.json", dir.string()));
    const json m = ReadManifest(mf);
    if (manifest.is_null()) {
      manifest = WithoutShard(m);
      manifest_file = mf;
    } else if (const std::string diff =
                   ManifestDifference(manifest, m, manifest_file.string(), mf.string());
               !diff.empty()) {
      throw std::runtime_error(
          fmt::format("merge: '{}' belongs to a different suite: {}", dir.string(), diff));
    }
    const std::string mark = m.value("shard", std::string("1/1"));
    if (!marks.insert(mark).second)
      throw std::runtime_error(fmt::format("merge: shard {} given twice", mark));
    RefuseSymlinks(dir, fmt::format("merge: shard '{}'", dir.string()));
  }
  // Every run of the suite exactly once, and each run directory holds the run the suite names.
  std::vector<std::pair<std::string, fs::path>> sources;
  for (const auto& run : manifest["runs"]) {
    const std::string id = run["id"].get<std::string>();
    std::vector<fs::path> found;
    for (const auto& dir : shards) {
      if (IsFinishedRun(dir / "runs" / id)) found.push_back(dir / "runs" / id);
    }
    if (found.empty())
      throw std::runtime_error(
          fmt::format("merge: run '{}' (listed in {}) is missing from every shard", id,
                      manifest_file.string()));
    if (found.size() > 1) {
      throw std::runtime_error(fmt::format("merge: run '{}' is in more than one shard ({} and {})",
                                           id, found[0].string(), found[1].string()));
    }
    if (run.contains("scenario_hash")) {
      const fs::path meta_file = found[0] / "meta.json";
      json meta;
      try {
        meta = json::parse(ReadFile(meta_file));
      } catch (const json::parse_error& e) {
        throw std::runtime_error(
            fmt::format("merge: {}: not valid JSON (at byte {})", meta_file.string(), e.byte));
      }
      const json hash = meta.is_object() ? meta.value("scenario_hash", json()) : json();
      if (hash != run["scenario_hash"]) {
        throw std::runtime_error(fmt::format(
            "merge: run '{}' in {} was run with another scenario (its scenario_hash {}, "
            "suite.json says {})",
            id, found[0].string(), hash.is_string() ? hash.get<std::string>() : "missing",
            run["scenario_hash"].get<std::string>()));
      }
    }
    sources.emplace_back(id, found[0]);
  }
  try {
    OutputDirectory output(out, overwrite ? ExistingOutput::kOverwrite : ExistingOutput::kRefuse,
                           shards, /*always_stage=*/true);
    const fs::path& tmp = output.dir();
    fs::create_directories(tmp / "runs");
    for (const auto& [id, src] : sources)
      fs::copy(src, tmp / "runs" / id, fs::copy_options::recursive);
    WriteFileAtomic(tmp / "suite.json", FormatJson(manifest));
    if (finish) finish(tmp);
    output.Commit();
  } catch (const fs::filesystem_error& e) {
    throw Named(e, fmt::format("merge: writing '{}' failed", out.string()));
  }
}

}  // namespace softmpc
