// A seeded, time-bounded fuzz test of the readers. Hundreds of mutated
// arm, scenario and log files, run metadata (meta.json, read by the report), suite manifests
// (suite.json, read by merge), suite files (read by `softmpc suite`) and --set values (applied
// to the seed scenario), each read (and, when it is valid and small, used: the arm's
// kinematics, the scenario's components and a short closed loop, the log's metrics and a
// pressure fit) in a forked child with a deadline. Every case must end in success or a clean
// error: an exception whose message names the file and carries no library-internal text.
// A signal (segfault, abort) is a crash, a child past its deadline a hang; both fail the test.
#include <fmt/core.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <random>
#include <sstream>
#include <thread>

#include "experiments/components.h"
#include "experiments/metrics.h"
#include "experiments/output.h"
#include "experiments/run_log.h"
#include "experiments/runner.h"
#include "experiments/suite_runner.h"
#include "experiments/work_limits.h"
#include "identification/log.h"
#include "identification/pressure_fit.h"
#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/kinematics.h"
#include "reports/report.h"
#include "test_helpers.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;

constexpr int kCasesPerKind = 100;  // arm, scenario, log, meta.json, suite.json, suite, --set
constexpr std::uint64_t kSeed = 16;
constexpr auto kCaseDeadline = std::chrono::seconds(20);
constexpr auto kTotalBudget = std::chrono::seconds(50);

enum Outcome { kSuccess = 0, kCleanError = 10, kUncleanError = 11 };

const char* const kNasty[] = {"0",      "-1",  "1e308", "-1e308", "1e30",       "nan",
                              ".nan",   "inf", "-.inf", "-0",     "2147483648", "9.3e18",
                              "1e-320", "abc", "''",    "[1, 2]", "{a: 1}",     "null",
                              "true",   "~",   "1e7",   "-65000", "0.0"};

// One random mutation of text: a number replaced by a nasty value, a line deleted, duplicated
// or swapped, the text truncated, or a byte replaced by YAML/CSV punctuation (or, with `bytes`,
// by one that is not UTF-8).
std::string Mutate(std::string text, std::mt19937_64& rng, bool bytes = false) {
  auto pick = [&](std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(rng() % n); };
  std::vector<std::string> lines;
  {
    std::size_t start = 0;
    for (std::size_t i = 0; i <= text.size(); ++i) {
      if (i == text.size() || text[i] == '\n') {
        lines.push_back(text.substr(start, i - start));
        start = i + 1;
      }
    }
  }
  auto join = [&]() {
    std::string out;
    for (std::size_t i = 0; i < lines.size(); ++i)
      out += lines[i] + (i + 1 < lines.size() ? "\n" : "");
    return out;
  };
  switch (rng() % (bytes ? 8 : 7)) {
    case 0:
    case 1: {  // a number (or word) replaced by a nasty value
      std::vector<std::pair<std::size_t, std::size_t>> tokens;
      for (std::size_t i = 0; i < text.size();) {
        if (std::isdigit(static_cast<unsigned char>(text[i])) || text[i] == '-' || text[i] == '.') {
          std::size_t j = i;
          while (j < text.size() && (std::isalnum(static_cast<unsigned char>(text[j])) ||
                                     text[j] == '.' || text[j] == '-' || text[j] == '+'))
            ++j;
          tokens.emplace_back(i, j - i);
          i = j;
        } else {
          ++i;
        }
      }
      if (tokens.empty()) return text;
      const auto [pos, len] = tokens[pick(tokens.size())];
      return text.replace(pos, len, kNasty[pick(std::size(kNasty))]);
    }
    case 2:
      if (lines.size() > 1) lines.erase(lines.begin() + pick(lines.size()));
      return join();
    case 3: {
      const std::size_t i = pick(lines.size());
      lines.insert(lines.begin() + i, lines[i]);
      return join();
    }
    case 4: {
      std::swap(lines[pick(lines.size())], lines[pick(lines.size())]);
      return join();
    }
    case 5:
      return text.substr(0, pick(text.size() + 1));
    case 7: {
      static const unsigned char kNotUtf8[] = {0xE9, 0xC0, 0xFF, 0x80, 0xE2};
      if (text.empty()) return text;
      text[pick(text.size())] = static_cast<char>(kNotUtf8[pick(sizeof(kNotUtf8))]);
      return text;
    }
    default: {
      static const char kPunct[] = "{}[]:,-\"'#&*!|>%@` \t\n";
      if (text.empty()) return text;
      text[pick(text.size())] = kPunct[pick(sizeof(kPunct) - 1)];
      return text;
    }
  }
}

// The child's work for one case; returns normally on success, throws on a clean or unclean
// error.
void UseArm(const fs::path& file) {
  const ArmModel arm = ArmModel::FromYaml(file);
  ArmData data = arm.MakeData();
  Eigen::VectorXd q = Eigen::VectorXd::Constant(arm.nq(), 0.1);
  Kinematics(arm, data, q);
}

void UseScenario(const fs::path& file) {
  const Scenario s = LoadScenario(file.string(), testing::SourceResolver());
  const WorkEstimate e = CheckWork("fuzz", s, WorkLimits{});
  RunComponents c = DefaultComponentFactory()(s);
  // Run it only when it is small (the fuzz test is bounded in time, not the runner).
  if (e.samples <= 60 && e.plant_steps <= 3000) {
    const RunResult r = RunClosedLoop(s, c);
    (void)ComputeMetrics(r.log, MetricsOptionsFor(s, c.p_max_pa));
  }
}

void UseLog(const fs::path& file) {
  const RunLog log = ReadLogCsv(file.string());
  CheckLogForMetrics(log, file.string());
  (void)ComputeMetrics(log, MetricsOptions{});
  const TimeSeriesLog ts = ReadLog(file);
  if (ts.has_p_cmd() && ts.has_p_meas()) {
    PressureFitOptions o;
    (void)FitPressureDynamics({ts}, o);
  }
}

// The fuzz directory's copy of the seed scenario (suite files and --set values use it, so that
// what they report about it names a file in the fuzz directory).
fs::path g_scenario;

// A short run of `s` when it is small (the fuzz test is bounded in time, not the runner).
void MaybeRun(const Scenario& s) {
  const WorkEstimate e = CheckWork("fuzz", s, WorkLimits{});
  RunComponents c = DefaultComponentFactory()(s);
  if (e.samples <= 60 && e.plant_steps <= 3000) {
    const RunResult r = RunClosedLoop(s, c);
    (void)ComputeMetrics(r.log, MetricsOptionsFor(s, c.p_max_pa));
  }
}

// A suite file: loaded, expanded, its manifest hashed, every run's work checked; the first run's
// components built and, when small, run.
void UseSuiteYaml(const fs::path& file) {
  const SuiteSpec spec = LoadSuite(file.string(), testing::SourceResolver());
  const std::vector<RunSpec> runs = ExpandSuite(spec, testing::SourceResolver());
  (void)SuiteManifest(spec.name, file.string(), runs);
  for (const auto& r : runs) (void)CheckWork(r.id, r.scenario, WorkLimits{});
  if (!runs.empty()) MaybeRun(runs.front().scenario);
}

// --set values, one per line, as `softmpc run --set` applies them to the seed scenario.
void UseSetValues(const fs::path& file) {
  std::vector<ScenarioOverride> overrides;
  std::istringstream in(testing::Slurp(file));
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) overrides.push_back(ParseSetOverride(line));
  const Scenario s = LoadScenario(g_scenario.string(), testing::SourceResolver(), overrides);
  (void)SuiteManifest(s.name, g_scenario.string(), SingleRun(s));  // hashed, as run does
  MaybeRun(s);
}

// meta.json of a run directory, read by the report.
void UseMeta(const fs::path& file) { (void)LoadRuns(file.parent_path()); }

// suite.json of a (one-shard) suite directory, read by merge.
void UseSuiteJson(const fs::path& file) {
  MergeShards({file.parent_path()}, file.parent_path().string() + "_merged", false);
}

struct Counts {
  int success = 0, clean_error = 0, unclean_error = 0, crash = 0, hang = 0;
  std::vector<std::string> problems;
  std::string outcomes;  ///< one line per case (file, exit code), written to outcomes.txt
};

// `also_named`: besides the file (or its directory), a message may name this instead (the
// --set option it is about).
void RunCase(const std::string& kind, const fs::path& file, void (*use)(const fs::path&),
             const fs::path& message_file, Counts* counts, const std::string& also_named = "") {
  std::fflush(nullptr);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    int code = kSuccess;
    std::string message;
    try {
      use(file);
    } catch (const std::exception& e) {
      message = e.what();
      // A merge error may name the shard directory or a run in it rather than suite.json.
      const bool names_file = message.find(file.string()) != std::string::npos ||
                              message.find(file.parent_path().string()) != std::string::npos ||
                              (!also_named.empty() && message.find(also_named) != std::string::npos);
      bool internal = false;
      for (const char* lib : {"json.exception", "yaml-cpp", "bad_alloc", "filesystem error",
                              "basic_string", "stoi", "stod", "vector::", "map::at",
                              "invalid UTF-8", "YAML::"})
        internal = internal || message.find(lib) != std::string::npos;
      code = names_file && !internal ? kCleanError : kUncleanError;
    } catch (...) {
      message = "non-std exception";
      code = kUncleanError;
    }
    if (code != kSuccess) testing::WriteText(message_file, message);
    std::fflush(nullptr);
    _exit(code);
  }
  const auto deadline = std::chrono::steady_clock::now() + kCaseDeadline;
  int status = 0;
  for (;;) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      ++counts->hang;
      counts->problems.push_back(fmt::format("{} {}: hang (killed after {} s)", kind, file.string(),
                                             kCaseDeadline.count()));
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (WIFSIGNALED(status)) {
    ++counts->crash;
    counts->problems.push_back(
        fmt::format("{} {}: crash (signal {})", kind, file.string(), WTERMSIG(status)));
    return;
  }
  counts->outcomes += fmt::format("{} {}\n", file.filename().string(), WEXITSTATUS(status));
  switch (WEXITSTATUS(status)) {
    case kSuccess:
      ++counts->success;
      break;
    case kCleanError:
      ++counts->clean_error;
      break;
    default:
      ++counts->unclean_error;
      counts->problems.push_back(fmt::format("{} {}: unclean error: {}", kind, file.string(),
                                             testing::Slurp(message_file)));
  }
}

TEST(Fuzz, MutatedArmScenarioAndLogFilesEndInSuccessOrACleanError) {
  const fs::path dir = testing::TempDir("fuzz");
  // The seed log: a short closed loop of the seed scenario.
  const std::string scenario_text = testing::Slurp(testing::TestData("fuzz_scenario.yaml"));
  const std::string arm_text = testing::Slurp(testing::SourceDir() + "/config/arms/sopra.yaml");
  std::string log_text;
  {
    const Scenario s =
        LoadScenario(testing::TestData("fuzz_scenario.yaml"), testing::SourceResolver());
    RunComponents c = DefaultComponentFactory()(s);
    RunLog log = RunClosedLoop(s, c).log;
    for (auto& row : log.rows) row.solve_ms = 1.0;  // measured wall time: not reproducible
    log_text = FormatLogCsv(log);
  }
  // The seed output directory: the seed scenario run as a one-run suite (meta.json,
  // suite.json).
  const fs::path seed_out = dir / "seed_out";
  {
    const Scenario s =
        LoadScenario(testing::TestData("fuzz_scenario.yaml"), testing::SourceResolver());
    const auto runs = SingleRun(s);
    SuiteRunOptions o;
    o.quiet = true;
    RunSuite(SuiteManifest("fuzz", "fuzz.yaml", runs), runs, DefaultComponentFactory(), seed_out,
             o);
  }
  const std::string run_id = "fuzz__quasi_static__cvode__s1";
  struct Kind {
    std::string name, ext, seed;
    void (*use)(const fs::path&);
    std::string in_output;  ///< "": a plain file; else its path inside a copy of seed_out
    std::string also_named = "";
  };
  g_scenario = dir / "fuzz_scenario.yaml";
  testing::WriteText(g_scenario, scenario_text);
  const std::string suite_text =
      "name: fuzz_suite\n"
      "scenarios: [fuzz_scenario.yaml]\n"
      "controllers:\n"
      "  - {type: quasi_static, name: qs, options: {gain: 0.5}}\n"
      "  - {type: quasi_static, name: qs_slow, rate_hz: 10}\n"
      "plants: [{type: cvode, step_s: 0.01, options: {rtol: 1.0e-6}}]\n"
      "seeds: [1, 2]\n"
      "overrides: {duration_s: 0.4, metrics: {skip_s: 0, max_lag_s: 0.2}}\n"
      "sweep: {name: r, values: [0.04, 0.05], set: {reference.radius_m: [0.04, 0.05]}}\n";
  const std::string set_text =
      "controller.options.gain=0.7\n"
      "plant.options.rtol=1.0e-5\n"
      "reference.radius_m=0.04\n"
      "duration_s=0.4\n"
      "obstacles=[{centre_m: [0.1, 0, -0.26], radius_m: 0.01}]\n"
      "delay={model: fixed, fixed_s: 0.02}\n";
  const std::vector<Kind> kinds = {
      {"arm", "yaml", arm_text, UseArm, ""},
      {"scenario", "yaml", scenario_text, UseScenario, ""},
      {"log", "csv", log_text, UseLog, ""},
      {"meta", "json", testing::Slurp(seed_out / "runs" / run_id / "meta.json"), UseMeta,
       "runs/" + run_id + "/meta.json"},
      {"suite", "json", testing::Slurp(seed_out / "suite.json"), UseSuiteJson, "suite.json"},
      {"suite_file", "yaml", suite_text, UseSuiteYaml, ""},
      {"set", "txt", set_text, UseSetValues, "", "--set"}};
  // The first five kinds draw from the stream they always drew from (their cases are the same as
  // before the suite files and --set values were added, which draw from their own).
  std::mt19937_64 rng(kSeed), rng_new(kSeed + 1);
  Counts counts;
  int cases = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < kCasesPerKind; ++i) {
    if (std::chrono::steady_clock::now() - start > kTotalBudget) break;
    for (const Kind& k : kinds) {
      std::string text = k.seed;
      const bool added = !k.also_named.empty() || k.name == "suite_file";
      std::mt19937_64& r = added ? rng_new : rng;
      const int mutations = 1 + static_cast<int>(r() % 3);
      for (int m = 0; m < mutations; ++m) text = Mutate(text, r, added);
      fs::path file = dir / fmt::format("{}_{:03}.{}", k.name, i, k.ext);
      if (!k.in_output.empty()) {
        const fs::path copy = dir / fmt::format("{}_{:03}", k.name, i);
        fs::copy(seed_out, copy, fs::copy_options::recursive);
        file = copy / k.in_output;
      }
      testing::WriteText(file, text);
      RunCase(k.name, file, k.use, dir / "message.txt", &counts, k.also_named);
      ++cases;
    }
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  fmt::print(
      "fuzz (seed {}): {} cases in {:.1f} s: {} success, {} clean error, {} unclean error, {} "
      "crash, {} hang\n",
      kSeed, cases, elapsed, counts.success, counts.clean_error, counts.unclean_error, counts.crash,
      counts.hang);
  testing::WriteText(dir / "outcomes.txt", counts.outcomes);
  for (const auto& p : counts.problems) ADD_FAILURE() << p;
  EXPECT_EQ(counts.crash, 0);
  EXPECT_EQ(counts.hang, 0);
  EXPECT_EQ(counts.unclean_error, 0);
  EXPECT_GE(cases, 280) << "too few cases ran in the time budget";
  EXPECT_GT(counts.success, 0);
  EXPECT_GT(counts.clean_error, 0);
}

}  // namespace
}  // namespace softmpc
