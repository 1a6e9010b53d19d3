#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "experiments/suite_runner.h"
#include "fakes.h"
#include "test_helpers.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::TreeContents;

struct FakeSuite {
  nlohmann::json manifest;
  std::vector<RunSpec> runs;
};

FakeSuite Load() {
  const SuiteSpec spec = LoadSuite(testing::TestData("fake_suite.yaml"), testing::SourceResolver());
  FakeSuite s;
  s.runs = ExpandSuite(spec, testing::SourceResolver());
  s.manifest = SuiteManifest(spec.name, "fake_suite.yaml", s.runs);
  return s;
}

SuiteRunOptions Quiet(int jobs = 1) {
  SuiteRunOptions o;
  o.jobs = jobs;
  o.quiet = true;
  return o;
}

int CountFinished(const fs::path& out) {
  int n = 0;
  std::error_code ec;
  if (!fs::exists(out / "runs", ec)) return 0;
  for (const auto& e : fs::directory_iterator(out / "runs", ec)) {
    if (e.path().filename().string().rfind(".tmp-", 0) != 0) ++n;
  }
  return n;
}

TEST(Suite, WritesOneDirectoryPerRunWithLogMetaAndMetrics) {
  const FakeSuite s = Load();
  const fs::path out = testing::TempDir("out") / "suite";
  const SuiteRunSummary sum =
      RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, Quiet());
  EXPECT_EQ(sum.total, 8);
  EXPECT_EQ(sum.completed, 8);
  EXPECT_EQ(sum.failed, 0);
  for (const auto& r : s.runs) {
    const fs::path dir = out / "runs" / r.id;
    ASSERT_TRUE(fs::exists(dir / "log.csv")) << r.id;
    const auto meta = nlohmann::json::parse(testing::Slurp(dir / "meta.json"));
    EXPECT_EQ(meta["run_id"], r.id);
    EXPECT_EQ(meta["seed"], r.scenario.seed);
    EXPECT_EQ(meta["scenario"], ScenarioToJson(r.scenario));
    EXPECT_FALSE(meta["build"]["git_revision"].get<std::string>().empty());
    EXPECT_EQ(meta["p_max_Pa"], testing::kFakePmax);
    const auto metrics = nlohmann::json::parse(testing::Slurp(dir / "metrics.json"));
    EXPECT_EQ(metrics["limit_violations"], 0);
  }
  // Nothing temporary is left behind.
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  }
}

TEST(Suite, ParallelJobsAndMergedShardsEqualOneUnshardedRun) {
  const FakeSuite s = Load();
  const fs::path base = testing::TempDir("base");
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, base / "serial", Quiet(1));
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, base / "parallel", Quiet(2));
  SuiteRunOptions threads = Quiet(3);
  threads.processes = false;
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, base / "threads", threads);
  const auto serial = TreeContents(base / "serial");
  EXPECT_EQ(serial.size(), 1u + 8 * 3);
  EXPECT_EQ(TreeContents(base / "parallel"), serial);
  EXPECT_EQ(TreeContents(base / "threads"), serial);

  std::vector<fs::path> shards;
  for (int k = 1; k <= 3; ++k) {
    SuiteRunOptions o = Quiet(2);
    o.shard_index = k;
    o.shard_count = 3;
    shards.push_back(base / fmt::format("shard{}", k));
    const SuiteRunSummary sum =
        RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, shards.back(), o);
    EXPECT_EQ(sum.total, k == 3 ? 2 : 3);
    EXPECT_EQ(CountFinished(shards.back()), sum.total);
  }
  MergeShards(shards, base / "merged", false);
  EXPECT_EQ(TreeContents(base / "merged"), serial);

  // A missing shard, a duplicated shard or an existing output is refused (shards of another
  // suite: Safety.MergeRefusesShardsRunWithDifferentScenarios).
  EXPECT_THROW(MergeShards({shards[0], shards[1]}, base / "m2", false), std::runtime_error);
  EXPECT_THROW(MergeShards({shards[0], shards[0], shards[1], shards[2]}, base / "m3", false),
               std::runtime_error);
  EXPECT_THROW(MergeShards(shards, base / "merged", false), std::runtime_error);  // exists
  EXPECT_FALSE(fs::exists(base / "m2"));
}

// A sweep: one run per value, each with its keys set, the value in its id and in its scenario
// (meta.json), independent runs that shard and merge like any suite's.
TEST(Suite, SweepRunsOncePerValueWithTheKeysSetAndMergesFromShards) {
  const SuiteSpec spec =
      LoadSuite(testing::TestData("fake_sweep.yaml"), testing::SourceResolver());
  const std::vector<RunSpec> runs = ExpandSuite(spec, testing::SourceResolver());
  ASSERT_EQ(runs.size(), 3u);
  const double rates[] = {10, 20, 40};
  const int lookahead[] = {1, 2, 4};
  for (int i = 0; i < 3; ++i) {
    const Scenario& sc = runs[i].scenario;
    EXPECT_EQ(sc.sweep_name, "rate_hz");
    EXPECT_EQ(sc.sweep_value, rates[i]);
    EXPECT_EQ(sc.control_rate_hz, rates[i]);
    EXPECT_EQ(sc.controller.options["lookahead"], lookahead[i]);
    EXPECT_EQ(runs[i].id, fmt::format("fake_circle__lead2__fake__rate_hz{:g}__s1", rates[i]));
    // The label survives the round trip through meta.json's scenario.
    const Scenario back = ParseScenario(ScenarioToJson(sc), "meta.json", nullptr, false);
    EXPECT_EQ(back.sweep_name, "rate_hz");
    EXPECT_EQ(back.sweep_value, rates[i]);
  }
  const nlohmann::json manifest = SuiteManifest(spec.name, "fake_sweep.yaml", runs);
  const fs::path base = testing::TempDir("sweep");
  RunSuite(manifest, runs, testing::MakeFakeComponents, base / "whole", Quiet(1));
  for (const auto& r : runs) {
    const auto meta = nlohmann::json::parse(testing::Slurp(base / "whole" / "runs" / r.id / "meta.json"));
    EXPECT_EQ(meta["scenario"]["sweep"]["value"], r.scenario.sweep_value);
    EXPECT_EQ(meta["scenario"]["controller"]["rate_hz"], r.scenario.control_rate_hz);
  }
  std::vector<fs::path> shards;
  for (int k = 1; k <= 2; ++k) {
    SuiteRunOptions o = Quiet(1);
    o.shard_index = k;
    o.shard_count = 2;
    shards.push_back(base / fmt::format("shard{}", k));
    RunSuite(manifest, runs, testing::MakeFakeComponents, shards.back(), o);
  }
  MergeShards(shards, base / "merged", false);
  EXPECT_EQ(TreeContents(base / "merged"), TreeContents(base / "whole"));
}

// A sweep key scoped to some controller types reaches only their runs (a horizon the lab's
// controllers do not have); the others keep their own options.
TEST(Suite, ASweepKeyForSomeControllersSetsOnlyTheirRuns) {
  const fs::path dir = testing::TempDir("scopedsweep");
  fs::copy_file(testing::TestData("fake_circle.yaml"), dir / "fake_circle.yaml");
  testing::WriteText(dir / "s.yaml",
                     "scenarios: [fake_circle.yaml]\n"
                     "controllers: [{type: fake_tracker, options: {lookahead: 3}}]\nplants: [fake]\n"
                     "sweep: {name: rate_hz, values: [10, 20], set: {controller.rate_hz: [10, 20],\n"
                     "  controller.options.lookahead: {values: [1, 2], controllers: [LIST]}}}\n");
  for (const std::string list : {"fake_tracker", "robust_mpc, pressure_mpc"}) {
    std::string text = testing::Slurp(dir / "s.yaml");
    text.replace(text.find("LIST"), 4, list);
    testing::WriteText(dir / "t.yaml", text);
    const auto runs = ExpandSuite(LoadSuite((dir / "t.yaml").string(), testing::SourceResolver()),
                                  testing::SourceResolver());
    ASSERT_EQ(runs.size(), 2u);
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(runs[i].scenario.control_rate_hz, 10.0 * (i + 1));
      EXPECT_EQ(runs[i].scenario.controller.options["lookahead"], list == "fake_tracker" ? i + 1 : 3)
          << list;
    }
  }
}

// A controller entry's per_scenario settings reach that scenario's runs of that controller only,
// on top of the entry's own options; a name no scenario has, or a key outside the entry, is refused.
TEST(Suite, PerScenarioSettingsReachOnlyThatScenariosRunsOfThatController) {
  const fs::path dir = testing::TempDir("perscenario");
  for (const std::string name : {"a", "b"}) {
    std::string text = testing::Slurp(testing::TestData("fake_circle.yaml"));
    text.replace(text.find("name: fake_circle"), 17, "name: " + name);
    testing::WriteText(dir / (name + ".yaml"), text);
  }
  const std::string head =
      "scenarios: [a.yaml, b.yaml]\nplants: [fake]\ncontrollers:\n"
      "  - {type: fake_tracker, name: plain, options: {lookahead: 3}}\n"
      "  - {type: fake_tracker, name: tuned, options: {lookahead: 3},\n";
  testing::WriteText(dir / "s.yaml", head + "     per_scenario: {b: {options.lookahead: 7, rate_hz: 30}}}\n");
  const auto runs = ExpandSuite(LoadSuite((dir / "s.yaml").string(), testing::SourceResolver()),
                                testing::SourceResolver());
  ASSERT_EQ(runs.size(), 4u);
  int tuned_b = 0;
  for (const auto& run : runs) {
    const bool set = run.scenario.name == "b" && run.scenario.controller.name == "tuned";
    tuned_b += set;
    EXPECT_EQ(run.scenario.controller.options["lookahead"], set ? 7 : 3) << run.id;
    if (set) EXPECT_EQ(run.scenario.control_rate_hz, 30.0) << run.id;
    else EXPECT_NE(run.scenario.control_rate_hz, 30.0) << run.id;
  }
  EXPECT_EQ(tuned_b, 1);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"     per_scenario: {c: {options.lookahead: 7}}}", "controllers[1].per_scenario.c"},
      {"     per_scenario: {b: {plant.step_s: 0.1}}}", "controllers[1].per_scenario.b.plant.step_s"},
      {"     per_scenario: {b: {}}}", "controllers[1].per_scenario.b"},
      {"     per_scenario: [b]}", "controllers[1].per_scenario"},
  };
  for (const auto& [yaml, key] : bad) {
    testing::WriteText(dir / "s.yaml", head + yaml + "\n");
    try {
      ExpandSuite(LoadSuite((dir / "s.yaml").string(), testing::SourceResolver()),
                  testing::SourceResolver());
      ADD_FAILURE() << "accepted: " << yaml;
    } catch (const ConfigError& e) {
      EXPECT_THAT(e.what(), HasSubstr("s.yaml")) << yaml;
      EXPECT_THAT(e.what(), HasSubstr(key)) << yaml;
    }
  }
}

// A controller entry's per_plant settings reach that plant's runs of that controller only (the
// plant named by its name, else its type); a plant name the suite does not have is refused.
TEST(Suite, PerPlantSettingsReachOnlyThatPlantsRunsOfThatController) {
  const fs::path dir = testing::TempDir("perplant");
  fs::copy_file(testing::TestData("fake_circle.yaml"), dir / "a.yaml",
                fs::copy_options::overwrite_existing);
  const std::string head =
      "scenarios: [a.yaml]\nplants: [fake, {type: fake, name: other}]\ncontrollers:\n"
      "  - {type: fake_tracker, name: plain, options: {lookahead: 3}}\n"
      "  - {type: fake_tracker, name: tuned, options: {lookahead: 3},\n";
  testing::WriteText(dir / "s.yaml",
                     head + "     per_plant: {other: {options.lookahead: 7}, fake: {rate_hz: 30}}}\n");
  const auto runs = ExpandSuite(LoadSuite((dir / "s.yaml").string(), testing::SourceResolver()),
                                testing::SourceResolver());
  ASSERT_EQ(runs.size(), 4u);
  int tuned = 0;
  for (const auto& run : runs) {
    const bool mine = run.scenario.controller.name == "tuned";
    tuned += mine;
    const bool other = mine && run.scenario.plant.name == "other";
    const bool fake = mine && run.scenario.plant.name == "fake";
    EXPECT_EQ(run.scenario.controller.options["lookahead"], other ? 7 : 3) << run.id;
    if (fake) EXPECT_EQ(run.scenario.control_rate_hz, 30.0) << run.id;
    else EXPECT_NE(run.scenario.control_rate_hz, 30.0) << run.id;
  }
  EXPECT_EQ(tuned, 2);
  for (const auto& [yaml, key] : std::vector<std::pair<std::string, std::string>>{
           {"     per_plant: {bullet: {options.lookahead: 7}}}", "controllers[1].per_plant.bullet"},
           {"     per_plant: {fake: {plant.step_s: 0.1}}}", "controllers[1].per_plant.fake.plant.step_s"},
           {"     per_plant: [fake]}", "controllers[1].per_plant"}}) {
    testing::WriteText(dir / "s.yaml", head + yaml + "\n");
    try {
      ExpandSuite(LoadSuite((dir / "s.yaml").string(), testing::SourceResolver()),
                  testing::SourceResolver());
      ADD_FAILURE() << "accepted: " << yaml;
    } catch (const ConfigError& e) {
      EXPECT_THAT(e.what(), HasSubstr("s.yaml")) << yaml;
      EXPECT_THAT(e.what(), HasSubstr(key)) << yaml;
    }
  }
}

TEST(Suite, BadSweepsAreRefusedNamingTheSuiteKey) {
  const fs::path dir = testing::TempDir("badsweep");
  for (const std::string f : {"fake_circle.yaml"})
    fs::copy_file(testing::TestData(f), dir / f);
  const std::string head =
      "scenarios: [fake_circle.yaml]\ncontrollers: [{type: fake_tracker}]\nplants: [fake]\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"sweep: {name: r, values: [1, 2], set: {controller.rate_hz: [10]}}",
       "sweep.set.controller.rate_hz"},
      {"sweep: {name: r, values: [1, 1], set: {controller.rate_hz: [10, 20]}}", "sweep.values[1]"},
      {"sweep: {name: r, values: [1], set: {nonsense.x: [1]}}", "sweep.set.nonsense.x"},
      {"sweep: {name: r, values: [1], set: {seed: [1]}}", "sweep.set.seed"},
      {"sweep: {name: r, values: [], set: {controller.rate_hz: []}}", "sweep.values"},
      {"sweep: {name: r, values: [1], set: {controller.rate_hz: [1]}, extra: 1}", "sweep.extra"},
      {"sweep: {name: r, values: [1], set: {controller.rate_hz: {values: [1], controllers: []}}}",
       "sweep.set.controller.rate_hz.controllers"},
      {"sweep: {name: r, values: [1], set: {controller.rate_hz: {values: [1, 2], controllers: [a]}}}",
       "sweep.set.controller.rate_hz.values"},
      {"sweep: {name: r, values: [1], set: {controller.rate_hz: {values: [1], only: [a]}}}",
       "sweep.set.controller.rate_hz.only"},
  };
  for (const auto& [yaml, key] : cases) {
    testing::WriteText(dir / "s.yaml", head + yaml + "\n");
    try {
      const SuiteSpec spec = LoadSuite((dir / "s.yaml").string(), testing::SourceResolver());
      ExpandSuite(spec, testing::SourceResolver());
      ADD_FAILURE() << "accepted: " << yaml;
    } catch (const ConfigError& e) {
      EXPECT_THAT(e.what(), HasSubstr("s.yaml")) << yaml;
      EXPECT_THAT(e.what(), HasSubstr(key)) << yaml;
    }
  }
}

TEST(Suite, ExistingOutputIsRefusedUnlessForcedOrResumed) {
  const FakeSuite s = Load();
  const fs::path out = testing::TempDir("out") / "suite";
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, Quiet());
  try {
    RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, Quiet());
    ADD_FAILURE() << "overwrote an existing output directory";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("--force"));
  }
  // --force replaces what softmpc wrote, and refuses (keeping it) a file it did not write.
  testing::WriteText(out / "marker", "x");
  SuiteRunOptions force = Quiet();
  force.existing = ExistingOutput::kOverwrite;
  EXPECT_THROW(RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, force),
               std::runtime_error);
  EXPECT_TRUE(fs::exists(out / "marker"));
  fs::remove(out / "marker");
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, force);

  SuiteRunOptions resume = Quiet();
  resume.existing = ExistingOutput::kResume;
  const SuiteRunSummary sum =
      RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, resume);
  EXPECT_EQ(sum.skipped, 8);
  EXPECT_EQ(sum.completed, 0);
  // Resuming with a different suite is refused.
  std::vector<RunSpec> fewer(s.runs.begin(), s.runs.begin() + 4);
  EXPECT_THROW(
      RunSuite(SuiteManifest("other", "x", fewer), fewer, testing::MakeFakeComponents, out, resume),
      std::runtime_error);
}

TEST(Suite, KilledSuiteResumedEqualsAnUninterruptedOne) {
  const FakeSuite s = Load();
  const fs::path base = testing::TempDir("kill");
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, base / "whole", Quiet());

  const fs::path out = base / "killed";
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    testing::g_fake_sleep_ms = 20;  // 30 steps per run → ~0.6 s per run
    try {
      RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, Quiet());
    } catch (...) {
    }
    _exit(0);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (CountFinished(out) < 2 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the suite finished before it was killed";
  const int finished = CountFinished(out);
  EXPECT_GE(finished, 2);
  EXPECT_LT(finished, 8);

  SuiteRunOptions resume = Quiet();
  resume.existing = ExistingOutput::kResume;
  const SuiteRunSummary sum =
      RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, resume);
  EXPECT_EQ(sum.skipped, finished);
  EXPECT_EQ(sum.completed, 8 - finished);
  EXPECT_EQ(TreeContents(out), TreeContents(base / "whole"));
}

TEST(Suite, AFailingRunFailsAloneAndIsRetriedOnResume) {
  FakeSuite s = Load();
  // Fails when its controller is built (after validation, which is skipped here).
  s.runs[3].scenario.controller.type = "no_such_controller";
  const fs::path out = testing::TempDir("fail") / "suite";
  SuiteRunOptions o = Quiet(2);
  o.validate_components = false;
  const SuiteRunSummary sum = RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, o);
  EXPECT_EQ(sum.failed, 1);
  EXPECT_EQ(sum.completed, 7);
  EXPECT_THAT(testing::Slurp(out / "failed" / (s.runs[3].id + ".txt")),
              HasSubstr("no_such_controller"));
  EXPECT_FALSE(fs::exists(out / "runs" / s.runs[3].id));
  s = Load();
  o.existing = ExistingOutput::kResume;
  const SuiteRunSummary again = RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, o);
  EXPECT_EQ(again.skipped, 7);
  EXPECT_EQ(again.completed, 1);
  EXPECT_FALSE(fs::exists(out / "failed" / (s.runs[3].id + ".txt")));
}

// Issue 31 item 8: before the first run a suite builds the components of each configuration
// once, not of every run (a 1e5-seed suite spent most of a minute on it); runs differing only in
// their seed are one configuration. The fake suite: 2 scenarios x 2 controllers x 2 seeds.
TEST(Suite, ComponentsAreCheckedOncePerConfigurationNotPerRun) {
  const FakeSuite s = Load();
  ASSERT_EQ(s.runs.size(), 8u);
  static std::atomic<int> built{0};
  built = 0;
  const ComponentFactory counting = [](const Scenario& sc) {
    ++built;
    return testing::MakeFakeComponents(sc);
  };
  SuiteRunOptions o = Quiet();
  o.processes = false;  // the runs build theirs in this process too: 4 checks + 8 runs
  RunSuite(s.manifest, s.runs, counting, testing::TempDir("once") / "suite", o);
  EXPECT_EQ(built.load(), 4 + 8);
}

// What the Python module's progress counts its total from (validation no longer builds every
// run): on_validated is called once with every run of the shard, before any output, and again
// with all of them on a resume that has nothing left to do.
TEST(Suite, OnValidatedIsGivenEveryRunOfTheShardBeforeAnyOutput) {
  const FakeSuite s = Load();
  const fs::path out = testing::TempDir("validated") / "suite";
  std::vector<std::string> ids;
  int calls = 0;
  fs::path writing = out;
  SuiteRunOptions o = Quiet(2);
  o.on_validated = [&](const std::vector<RunSpec>& runs) {
    ++calls;
    EXPECT_FALSE(fs::exists(writing)) << writing;  // before any output
    for (const auto& r : runs) ids.push_back(r.id);
  };
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, o);
  std::vector<std::string> all;
  for (const auto& r : s.runs) all.push_back(r.id);
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(ids, all);
  // A shard: its runs only.
  ids.clear();
  o.shard_index = 2;
  o.shard_count = 2;
  writing = out.string() + "-2of2";
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, writing, o);
  std::vector<std::string> shard;
  for (const auto& r : ShardOf(s.runs, 2, 2)) shard.push_back(r.id);
  EXPECT_EQ(ids, shard);
  EXPECT_LT(ids.size(), all.size());
  // A resume with every run finished: all of them again (they count as done).
  ids.clear();
  o.shard_index = o.shard_count = 1;
  o.existing = ExistingOutput::kResume;
  o.on_validated = [&](const std::vector<RunSpec>& runs) {
    for (const auto& r : runs) ids.push_back(r.id);
  };
  const SuiteRunSummary again = RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, o);
  EXPECT_EQ(again.skipped, 8);
  EXPECT_EQ(ids, all);
}

// Item 8: a long expansion says how far it is (every 10000 runs), the total known up front.
TEST(Suite, ALongExpansionReportsItsProgress) {
  const fs::path dir = testing::TempDir("long_expansion");
  std::string seeds;
  for (int i = 0; i < 10000; ++i) seeds += (i ? ", " : "") + std::to_string(i);
  testing::WriteText(dir / "long.yaml", "name: long\nscenarios: [" +
                                            testing::TestData("fake_circle.yaml") + "]\nseeds: [" +
                                            seeds + "]\n");
  const SuiteSpec spec = LoadSuite((dir / "long.yaml").string(), testing::SourceResolver());
  std::vector<std::pair<std::size_t, std::size_t>> calls;
  const std::vector<RunSpec> runs =
      ExpandSuite(spec, testing::SourceResolver(),
                  [&](std::size_t done, std::size_t total) { calls.emplace_back(done, total); });
  EXPECT_EQ(runs.size(), 10000u);
  EXPECT_EQ(calls, (std::vector<std::pair<std::size_t, std::size_t>>{{10000, 10000}}));
}

TEST(Suite, BadConfigurationLeavesNoOutput) {
  FakeSuite s = Load();
  s.runs[5].scenario.controller.type = "no_such_controller";
  const fs::path out = testing::TempDir("bad") / "suite";
  EXPECT_THROW(RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, Quiet()),
               ConfigError);
  EXPECT_FALSE(fs::exists(out));
}

TEST(Suite, ShardArgumentIsParsedStrictly) {
  int k = 0, n = 0;
  ParseShard("2/8", &k, &n);
  EXPECT_EQ(k, 2);
  EXPECT_EQ(n, 8);
  for (const char* bad : {"0/3", "4/3", "2", "a/b", "1/0", "1/2x"}) {
    EXPECT_THROW(ParseShard(bad, &k, &n), std::invalid_argument) << bad;
  }
}

}  // namespace
}  // namespace softmpc
