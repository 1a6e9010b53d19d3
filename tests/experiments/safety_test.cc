// Data safety: --force and merge never destroy what they did not write, run
// ids from suite.json cannot escape their directory, corrupted manifests are named errors, and
// resume/merge compare what was run (the resolved scenario), not the path it was read from.
#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include "experiments/output.h"
#include "experiments/suite_runner.h"
#include "fakes.h"
#include "test_helpers.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using testing::TreeContents;

struct FakeSuite {
  nlohmann::json manifest;
  std::vector<RunSpec> runs;
};

FakeSuite Load(const std::string& source = "fake_suite.yaml") {
  const SuiteSpec spec = LoadSuite(testing::TestData("fake_suite.yaml"), testing::SourceResolver());
  FakeSuite s;
  s.runs = ExpandSuite(spec, testing::SourceResolver());
  s.manifest = SuiteManifest(spec.name, source, s.runs);
  return s;
}

SuiteRunOptions Quiet(ExistingOutput existing = ExistingOutput::kRefuse, int k = 1, int n = 1) {
  SuiteRunOptions o;
  o.quiet = true;
  o.existing = existing;
  o.shard_index = k;
  o.shard_count = n;
  return o;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

// Changes the working directory for one scope.
struct ChangeDir {
  explicit ChangeDir(const fs::path& to) : old(fs::current_path()) { fs::current_path(to); }
  ~ChangeDir() { fs::current_path(old); }
  fs::path old;
};

TEST(Safety, ForceRefusesADirectorySoftmpcDidNotWrite) {
  const FakeSuite s = Load();
  const fs::path dir = testing::TempDir("foreign");
  testing::WriteText(dir / "thesis.tex", "years of work");
  const std::string e = ErrorOf([&] {
    RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, dir,
             Quiet(ExistingOutput::kOverwrite));
  });
  EXPECT_THAT(e, HasSubstr("not a softmpc output directory"));
  EXPECT_THAT(e, HasSubstr(dir.string()));
  EXPECT_EQ(testing::Slurp(dir / "thesis.tex"), "years of work");
}

TEST(Safety, ForceRefusesTheWorkingDirectoryItsParentsAndHome) {
  const FakeSuite s = Load();
  const fs::path base = testing::TempDir("cwd");
  // A softmpc output that is also the working directory (or holds it) is still refused.
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, base / "out", Quiet());
  fs::create_directories(base / "out" / "sub");
  const auto before = TreeContents(base / "out");
  {
    ChangeDir cd(base / "out");
    EXPECT_THAT(ErrorOf([&] {
                  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, ".",
                           Quiet(ExistingOutput::kOverwrite));
                }),
                HasSubstr("working directory"));
  }
  {
    ChangeDir cd(base / "out" / "sub");
    EXPECT_THAT(ErrorOf([&] {
                  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, "..",
                           Quiet(ExistingOutput::kOverwrite));
                }),
                HasSubstr("working directory or one of its parents"));
  }
  EXPECT_EQ(TreeContents(base / "out"), before);
  EXPECT_THAT(ErrorOf([&] { CheckReplaceable("/"); }), HasSubstr("root"));
  const char* home = std::getenv("HOME");
  const std::string old_home = home ? home : "";
  setenv("HOME", (base / "out").c_str(), 1);
  EXPECT_THAT(ErrorOf([&] { CheckReplaceable(base / "out"); }), HasSubstr("$HOME"));
  setenv("HOME", old_home.c_str(), 1);
  // A softmpc output elsewhere is replaceable (once the sub/ made above, which softmpc did not
  // write, is gone).
  fs::remove(base / "out" / "sub");
  EXPECT_NO_THROW(CheckReplaceable(base / "out"));
}

TEST(Safety, MergeRefusesAnOutThatIsContainsOrLiesInsideAShard) {
  const FakeSuite s = Load();
  const fs::path base = testing::TempDir("merge");
  const fs::path c1 = base / "c1", c2 = base / "c2";
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, c1, Quiet({}, 1, 2));
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, c2, Quiet({}, 2, 2));
  const auto before = TreeContents(c1);
  for (const fs::path& out :
       {c1, fs::path(c1.string() + "/"), c1 / "merged", base, base / "." / "c2"}) {
    SCOPED_TRACE(out.string());
    const std::string e = ErrorOf([&] { MergeShards({c1, c2}, out, /*overwrite=*/true); });
    EXPECT_THAT(e, HasSubstr("is, contains or lies inside the shard"));
  }
  EXPECT_EQ(TreeContents(c1), before);
  EXPECT_FALSE(fs::exists(base / "c1.tmp-merge"));
  // A proper --out works, and --force on it again keeps the shards.
  MergeShards({c1, c2}, base / "all", false);
  MergeShards({c1, c2}, base / "all", true);
  EXPECT_EQ(TreeContents(c1), before);
  // --force on a foreign directory is refused before anything is deleted.
  fs::create_directories(base / "foreign");
  testing::WriteText(base / "foreign" / "x", "keep");
  EXPECT_THAT(ErrorOf([&] {
                MergeShards({c1, c2}, base / "foreign", true);
              }),
              HasSubstr("not a softmpc output directory"));
  EXPECT_EQ(testing::Slurp(base / "foreign" / "x"), "keep");
}

TEST(Safety, RunIdsFromSuiteJsonCannotLeaveTheirDirectory) {
  const FakeSuite s = Load();
  const fs::path base = testing::TempDir("ids");
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, base / "a", Quiet());
  for (const std::string bad : {"../../escape", "a/b", "..", ".hidden", ""}) {
    SCOPED_TRACE(bad);
    nlohmann::json m = nlohmann::json::parse(testing::Slurp(base / "a" / "suite.json"));
    m["runs"][1]["id"] = bad;
    testing::WriteText(base / "a" / "suite.json", m.dump(2));
    const std::string e = ErrorOf([&] { MergeShards({base / "a"}, base / "m", false); });
    EXPECT_THAT(e, HasSubstr("runs[1].id"));
    EXPECT_THAT(e, HasSubstr("not a valid run id"));
    EXPECT_FALSE(fs::exists(base / "m"));
  }
  EXPECT_FALSE(IsValidRunId("../x"));
  EXPECT_FALSE(IsValidRunId("x/y"));
  EXPECT_TRUE(IsValidRunId(s.runs[0].id));
}

TEST(Safety, CorruptedSuiteJsonIsANamedErrorNotALibraryMessage) {
  const FakeSuite s = Load();
  const fs::path base = testing::TempDir("corrupt");
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, base / "a", Quiet());
  const std::string good = testing::Slurp(base / "a" / "suite.json");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {good.substr(0, good.size() / 2), "not valid JSON"},
      {"[1, 2]", "expected a JSON object"},
      {R"({"suite": "fake_suite", "runs": 3})", "'runs'"},
      {R"({"suite": "fake_suite", "runs": [{"id": 5, "index": 0}]})", "runs[0].id"},
      {R"({"suite": 7, "runs": []})", "'suite'"},
  };
  for (const auto& [text, expect] : cases) {
    SCOPED_TRACE(expect);
    testing::WriteText(base / "a" / "suite.json", text);
    for (const std::string& e : {ErrorOf([&] {
                                   RunSuite(s.manifest, s.runs, testing::MakeFakeComponents,
                                            base / "a", Quiet(ExistingOutput::kResume));
                                 }),
                                 ErrorOf([&] { MergeShards({base / "a"}, base / "m", false); })}) {
      EXPECT_THAT(e, HasSubstr((base / "a" / "suite.json").string()));
      EXPECT_THAT(e, HasSubstr(expect));
      EXPECT_THAT(e, Not(HasSubstr("json.exception")));
    }
  }
}

TEST(Safety, ResumeComparesTheResolvedScenarioNotThePath) {
  const FakeSuite s = Load("fake_suite.yaml");
  const fs::path out = testing::TempDir("resume") / "suite";
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, Quiet());
  // The same suite named by another path resumes.
  const FakeSuite same = Load("/somewhere/else/fake_suite.yaml");
  const SuiteRunSummary sum = RunSuite(same.manifest, same.runs, testing::MakeFakeComponents, out,
                                       Quiet(ExistingOutput::kResume));
  EXPECT_EQ(sum.skipped, 8);
  // An edited duration is refused, naming the runs it changes.
  FakeSuite edited = Load();
  for (int i : {2, 5}) edited.runs[i].scenario.duration_s = 2;
  edited.manifest = SuiteManifest("fake_suite", "fake_suite.yaml", edited.runs);
  const std::string e = ErrorOf([&] {
    RunSuite(edited.manifest, edited.runs, testing::MakeFakeComponents, out,
             Quiet(ExistingOutput::kResume));
  });
  EXPECT_THAT(e, HasSubstr("2 run(s)"));
  EXPECT_THAT(e, HasSubstr(s.runs[2].id));
  EXPECT_THAT(e, HasSubstr(s.runs[5].id));
  EXPECT_THAT(e, Not(HasSubstr(s.runs[3].id)));
  EXPECT_NE(ScenarioHash(s.runs[2].scenario), ScenarioHash(edited.runs[2].scenario));
  EXPECT_EQ(ScenarioHash(s.runs[3].scenario), ScenarioHash(edited.runs[3].scenario));
}

TEST(Safety, ResumingASuiteWithoutScenarioHashesSaysWhy) {
  const FakeSuite s = Load();
  const fs::path out = testing::TempDir("old") / "suite";
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, Quiet());
  nlohmann::json m = nlohmann::json::parse(testing::Slurp(out / "suite.json"));
  for (auto& run : m["runs"]) run.erase("scenario_hash");
  testing::WriteText(out / "suite.json", m.dump(2));
  const std::string e = ErrorOf([&] {
    RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, Quiet(ExistingOutput::kResume));
  });
  EXPECT_THAT(e, HasSubstr("has no scenario_hash (written by an older softmpc)"));
  EXPECT_THAT(e, HasSubstr("--force"));
}

TEST(Safety, MergeRefusesShardsRunWithDifferentScenarios) {
  const FakeSuite s = Load("fake_suite.yaml");
  FakeSuite edited = Load("/abs/path/fake_suite.yaml");
  edited.runs[1].scenario.duration_s = 2;
  edited.manifest = SuiteManifest("fake_suite", "/abs/path/fake_suite.yaml", edited.runs);
  const fs::path base = testing::TempDir("mergehash");
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, base / "c1", Quiet({}, 1, 2));
  RunSuite(edited.manifest, edited.runs, testing::MakeFakeComponents, base / "c2", Quiet({}, 2, 2));
  const std::string e = ErrorOf([&] {
    MergeShards({base / "c1", base / "c2"}, base / "m", false);
  });
  EXPECT_THAT(e, HasSubstr("scenario_hash"));
  EXPECT_THAT(e, HasSubstr(s.runs[1].id));
  EXPECT_FALSE(fs::exists(base / "m"));
  // Unedited shards from another path merge.
  const FakeSuite other = Load("/abs/path/fake_suite.yaml");
  RunSuite(other.manifest, other.runs, testing::MakeFakeComponents, base / "c3", Quiet({}, 2, 2));
  EXPECT_NO_THROW(MergeShards({base / "c1", base / "c3"}, base / "m", false));
  // A run directory swapped for one run with another scenario is caught by its meta.json.
  fs::remove_all(base / "c3" / "runs" / s.runs[1].id);
  fs::copy(base / "c2" / "runs" / s.runs[1].id, base / "c3" / "runs" / s.runs[1].id,
           fs::copy_options::recursive);
  EXPECT_THAT(ErrorOf([&] {
                MergeShards({base / "c1", base / "c3"}, base / "m2", false);
              }),
              HasSubstr("was run with another scenario"));
}

}  // namespace
}  // namespace softmpc
