// Issue 31, items 1-6: the output directory loses nothing and mixes nothing. --force replaces
// only what softmpc wrote (its record, .softmpc-output), never an input, and only once the new
// output is complete; resume and merge check every kept run and every file a run reads; no
// temporary name can collide; symlinks in output and shard trees are refused; one command at a
// time per output directory.
#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <random>

#include "experiments/output.h"
#include "experiments/suite_runner.h"
#include "fakes.h"
#include "test_helpers.h"
#include "tests/common/output_fixtures.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using testing::ErrorOf;
using testing::OutputTree;

struct FakeSuite {
  nlohmann::json manifest;
  std::vector<RunSpec> runs;
};

// The fake suite (8 runs), or its first `count` runs; `seed_shift` makes another suite's runs
// (same ids, other results).
FakeSuite Load(std::size_t count = 8, std::uint64_t seed_shift = 0) {
  const SuiteSpec spec = LoadSuite(testing::TestData("fake_suite.yaml"), testing::SourceResolver());
  FakeSuite s;
  s.runs = ExpandSuite(spec, testing::SourceResolver());
  s.runs.resize(std::min(count, s.runs.size()));
  for (auto& r : s.runs) r.scenario.seed += seed_shift;
  s.manifest = SuiteManifest(spec.name, "fake_suite.yaml", s.runs);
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

void RunInto(const FakeSuite& s, const fs::path& out, const SuiteRunOptions& o = Quiet()) {
  RunSuite(s.manifest, s.runs, testing::MakeFakeComponents, out, o);
}

// Item 1: the reproducer, a stray meta.json (or suite.json) beside the user's file.
TEST(OutputSafety, ForceRefusesAStrayMetaJsonAndKeepsTheFilesBesideIt) {
  const FakeSuite s = Load(2);
  for (const std::string stray : {"meta.json", "suite.json"}) {
    SCOPED_TRACE(stray);
    const fs::path dir = testing::TempDir("proj_" + stray);
    testing::WriteText(dir / stray, "{}");
    testing::WriteText(dir / "thesis.tex", "keep");
    const std::string e = ErrorOf([&] { RunInto(s, dir, Quiet(ExistingOutput::kOverwrite)); });
    EXPECT_THAT(e, HasSubstr("not a softmpc output directory"));
    EXPECT_EQ(testing::Slurp(dir / "thesis.tex"), "keep");
    EXPECT_EQ(testing::Slurp(dir / stray), "{}");
  }
}

// Item 1 (and the tests' "a foreign file anywhere survives every command with --force"): suite
// and merge --force refuse an output holding a file softmpc did not write, wherever it is, and
// name it.
TEST(OutputSafety, AForeignFileAnywhereInAnOutputSurvivesForce) {
  const FakeSuite s = Load(4);
  const fs::path base = testing::TempDir("anywhere");
  RunInto(s, base / "c1", Quiet({}, 1, 2));
  RunInto(s, base / "c2", Quiet({}, 2, 2));
  RunInto(s, base / "out");
  MergeShards({base / "c1", base / "c2"}, base / "merged", false);
  const std::string id = s.runs[0].id;
  for (const std::string& where : std::vector<std::string>{"notes.txt", ".notes", "runs/notes.txt",
                                                           "runs/" + id + "/notes.txt",
                                                           "runs/" + id + "/sub/deep.txt"}) {
    SCOPED_TRACE(where);
    for (const fs::path& out : {base / "out", base / "merged"}) {
      fs::create_directories((out / where).parent_path());
      testing::WriteText(out / where, "mine");
      const auto before = OutputTree(out);
      const std::string by_suite =
          ErrorOf([&] { RunInto(s, out, Quiet(ExistingOutput::kOverwrite)); });
      EXPECT_THAT(by_suite, HasSubstr(where));
      const std::string by_merge =
          ErrorOf([&] { MergeShards({base / "c1", base / "c2"}, out, true); });
      EXPECT_THAT(by_merge, HasSubstr(where));
      EXPECT_EQ(OutputTree(out), before);
      fs::remove(out / where);
      if (where.find("sub/") != std::string::npos) fs::remove(out / "runs" / id / "sub");
    }
  }
  // Without the foreign file, --force replaces both.
  EXPECT_NO_THROW(RunInto(s, base / "out", Quiet(ExistingOutput::kOverwrite)));
  EXPECT_NO_THROW(MergeShards({base / "c1", base / "c2"}, base / "merged", true));
  EXPECT_EQ(OutputTree(base / "merged"), OutputTree(base / "out"));
}

// Item 1: the scenario being run, inside the output directory, is an input: never deleted.
TEST(OutputSafety, ForceNeverDeletesAnInputOfTheCommand) {
  const fs::path dir = testing::TempDir("input");
  const FakeSuite s = Load(1);
  RunInto(s, dir / "r2");
  fs::copy_file(testing::TestData("fake_circle.yaml"), dir / "r2" / "my.yaml");
  Scenario sc = LoadScenario((dir / "r2" / "my.yaml").string(), testing::SourceResolver());
  const std::vector<RunSpec> runs = SingleRun(sc);
  const std::string e = ErrorOf([&] {
    RunSuite(SuiteManifest(sc.name, (dir / "r2" / "my.yaml").string(), runs), runs,
             testing::MakeFakeComponents, dir / "r2", Quiet(ExistingOutput::kOverwrite));
  });
  EXPECT_THAT(e, HasSubstr("my.yaml"));
  EXPECT_TRUE(fs::exists(dir / "r2" / "my.yaml"));
}

// Item 2: SIGKILL at random points of suite --force leaves the old output or the new one,
// complete, never a mixture or a half-deleted directory.
TEST(OutputSafety, AKilledForceLeavesTheOldOutputOrTheNewComplete) {
  const FakeSuite old_suite = Load(3), new_suite = Load(3, 100);
  const fs::path base = testing::TempDir("kill");
  RunInto(old_suite, base / "old");
  RunInto(new_suite, base / "new");
  const auto old_tree = OutputTree(base / "old"), new_tree = OutputTree(base / "new");
  ASSERT_NE(old_tree, new_tree);
  // How long a --force takes here (a scale for the kill points, not a check).
  fs::copy(base / "old", base / "out", fs::copy_options::recursive);
  const auto t0 = std::chrono::steady_clock::now();
  RunInto(new_suite, base / "out", Quiet(ExistingOutput::kOverwrite));
  const auto full = std::chrono::duration_cast<std::chrono::microseconds>(
      std::chrono::steady_clock::now() - t0);
  ASSERT_EQ(OutputTree(base / "out"), new_tree);
  std::mt19937 rng(31);
  std::uniform_int_distribution<long> at(0, full.count() * 11 / 10);
  int killed = 0;
  for (int i = 0; i < 12; ++i) {  // a dozen points, as the test list asks
    fs::remove_all(base / "out");
    fs::copy(base / "old", base / "out", fs::copy_options::recursive);
    const std::chrono::microseconds delay(at(rng));
    SCOPED_TRACE(fmt::format("killed after {} us of about {} us", delay.count(), full.count()));
    killed += testing::KillAfter(
        [&] { RunInto(new_suite, base / "out", Quiet(ExistingOutput::kOverwrite)); }, delay);
    const auto tree = OutputTree(base / "out");
    EXPECT_TRUE(tree == old_tree || tree == new_tree)
        << tree.size() << " files, neither the old output nor the new";
  }
  EXPECT_GT(killed, 0);
  // What a killed --force left beside it does not stop the next one.
  EXPECT_NO_THROW(RunInto(new_suite, base / "out", Quiet(ExistingOutput::kOverwrite)));
  EXPECT_EQ(OutputTree(base / "out"), new_tree);
}

// Item 2 (and 4): the same for merge --force over an earlier merge.
TEST(OutputSafety, AKilledMergeLeavesTheOldOutputOrTheNewComplete) {
  const FakeSuite old_suite = Load(4), new_suite = Load(4, 100);
  const fs::path base = testing::TempDir("killmerge");
  RunInto(old_suite, base / "o1", Quiet({}, 1, 2));
  RunInto(old_suite, base / "o2", Quiet({}, 2, 2));
  RunInto(new_suite, base / "n1", Quiet({}, 1, 2));
  RunInto(new_suite, base / "n2", Quiet({}, 2, 2));
  MergeShards({base / "o1", base / "o2"}, base / "old", false);
  MergeShards({base / "n1", base / "n2"}, base / "new", false);
  const auto old_tree = OutputTree(base / "old"), new_tree = OutputTree(base / "new");
  ASSERT_NE(old_tree, new_tree);
  MergeShards({base / "o1", base / "o2"}, base / "out", false);
  const auto t0 = std::chrono::steady_clock::now();
  MergeShards({base / "n1", base / "n2"}, base / "out", true);
  const auto full = std::chrono::duration_cast<std::chrono::microseconds>(
      std::chrono::steady_clock::now() - t0);
  std::mt19937 rng(4);
  std::uniform_int_distribution<long> at(0, full.count() * 11 / 10);
  for (int i = 0; i < 12; ++i) {
    fs::remove_all(base / "out");
    MergeShards({base / "o1", base / "o2"}, base / "out", false);
    const std::chrono::microseconds delay(at(rng));
    SCOPED_TRACE(fmt::format("killed after {} us of about {} us", delay.count(), full.count()));
    testing::KillAfter([&] { MergeShards({base / "n1", base / "n2"}, base / "out", true); },
                       delay);
    const auto tree = OutputTree(base / "out");
    EXPECT_TRUE(tree == old_tree || tree == new_tree)
        << tree.size() << " files, neither the old output nor the new";
  }
}

// The tree without softmpc's temporaries (a run being assembled, runs/.tmp-*, and
// WriteFileAtomic's *.tmp-<pid>-<n>): what a reader of the output sees.
std::map<std::string, std::string> WithoutTemporaries(std::map<std::string, std::string> tree) {
  for (auto it = tree.begin(); it != tree.end();) {
    const bool tmp = it->first.find("/.tmp-") != std::string::npos ||
                     it->first.rfind(".tmp-", 0) == 0 ||
                     it->first.find(".tmp-") != std::string::npos;
    it = tmp ? tree.erase(it) : std::next(it);
  }
  return tree;
}

// A command killed while it wrote suite.json leaves WriteFileAtomic's temporary; the next resume
// removes it (it holds the output's lock) and its output is the complete one.
TEST(OutputSafety, AResumeRemovesTheSuiteFileTemporaryAKilledCommandLeft) {
  const FakeSuite s = Load(6);
  const fs::path base = testing::TempDir("stale_suite_tmp");
  RunInto(s, base / "full");
  fs::copy(base / "full", base / "out", fs::copy_options::recursive);
  testing::WriteText(base / "out" / "suite.json.tmp-99999-2", "");
  RunInto(s, base / "out", Quiet(ExistingOutput::kResume));
  EXPECT_FALSE(fs::exists(base / "out" / "suite.json.tmp-99999-2"));
  EXPECT_EQ(OutputTree(base / "out"), OutputTree(base / "full"));
}

// The test list: a resume killed at a dozen random points leaves every run it had
// finished and every run it finishes whole (each run directory is the complete run or absent,
// suite.json as it was), and the next resume completes the suite to what an uninterrupted one
// writes.
TEST(OutputSafety, AKilledResumeLeavesEveryRunWholeOrAbsent) {
  const FakeSuite s = Load(6);
  const fs::path base = testing::TempDir("killresume");
  RunInto(s, base / "full");
  const auto full = OutputTree(base / "full");
  // The interrupted suite: its first two runs finished.
  fs::copy(base / "full", base / "partial", fs::copy_options::recursive);
  for (std::size_t i = 2; i < s.runs.size(); ++i) fs::remove_all(base / "partial" / "runs" / s.runs[i].id);
  // How long a resume takes in a forked child, as the kills see it (a scale, not a check).
  fs::copy(base / "partial", base / "out", fs::copy_options::recursive);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_FALSE(testing::KillAfter(
      [&] { RunInto(s, base / "out", Quiet(ExistingOutput::kResume)); }, std::chrono::seconds(60)));
  const auto whole = std::chrono::duration_cast<std::chrono::microseconds>(
      std::chrono::steady_clock::now() - t0);
  ASSERT_EQ(OutputTree(base / "out"), full);
  // A dozen points, one at random in each twelfth of the (10 % longer) duration.
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(0, 1);
  int killed = 0;
  for (int i = 0; i < 12; ++i) {
    fs::remove_all(base / "out");
    fs::copy(base / "partial", base / "out", fs::copy_options::recursive);
    const std::chrono::microseconds delay(
        static_cast<long>((i + u(rng)) / 12 * 1.1 * static_cast<double>(whole.count())));
    SCOPED_TRACE(fmt::format("killed after {} us of about {} us", delay.count(), whole.count()));
    killed += testing::KillAfter(
        [&] { RunInto(s, base / "out", Quiet(ExistingOutput::kResume)); }, delay);
    const auto tree = WithoutTemporaries(OutputTree(base / "out"));
    for (const auto& [file, content] : tree) {
      ASSERT_TRUE(full.count(file)) << file << ": not in the complete output";
      EXPECT_EQ(content, full.at(file)) << file;
    }
    EXPECT_TRUE(tree.count("suite.json"));
    for (const auto& run : s.runs) {  // each run whole or absent
      int present = 0, files = 0;
      for (const auto& [file, content] : full) {
        if (file.rfind("runs/" + run.id + "/", 0) != 0) continue;
        ++files;
        present += tree.count(file) > 0;
      }
      EXPECT_TRUE(present == 0 || present == files) << run.id << ": " << present << " of " << files;
    }
    // The next resume finishes it.
    EXPECT_NO_THROW(RunInto(s, base / "out", Quiet(ExistingOutput::kResume)));
    EXPECT_EQ(OutputTree(base / "out"), full);
  }
  EXPECT_GT(killed, 0);
}

// Item 2: a path softmpc cannot use is named with the reason, not as a library's text.
TEST(OutputSafety, AnUnusableOutputPathIsNamedWithoutLibraryText) {
  const FakeSuite s = Load(1);
  const fs::path dir = testing::TempDir("unusable");
  testing::WriteText(dir / "file", "x");
  for (const ExistingOutput e : {ExistingOutput::kRefuse, ExistingOutput::kOverwrite,
                                 ExistingOutput::kResume}) {
    const std::string why = ErrorOf([&] { RunInto(s, dir / "file" / "out", Quiet(e)); });
    EXPECT_THAT(why, HasSubstr((dir / "file").string()));
    EXPECT_THAT(why, Not(HasSubstr("filesystem error")));
  }
  const std::string why = ErrorOf([&] { MergeShards({dir / "file"}, dir / "file" / "m", true); });
  EXPECT_THAT(why, Not(HasSubstr("filesystem error")));
}

// Item 3: the hash covers the content of every file a run reads, the plant's own arm file
// (plant.options.mismatch.arm_file) included.
TEST(OutputSafety, TheScenarioHashCoversEveryFileTheRunReads) {
  const fs::path dir = testing::TempDir("hash");
  fs::copy_file(testing::SourceDir() + "/config/arms/sopra_identified.yaml", dir / "plant_arm.yaml");
  std::string yaml = testing::Slurp(testing::TestData("fake_circle.yaml"));
  const std::size_t at = yaml.find("plant: {type: fake");
  yaml.replace(at, yaml.find('\n', at) - at,
               fmt::format("plant: {{type: twin, step_s: 0.01, options: {{mismatch: {{arm_file: {}}}}}}}",
                           (dir / "plant_arm.yaml").string()));
  testing::WriteText(dir / "twin.yaml", yaml);
  const Scenario before = LoadScenario((dir / "twin.yaml").string(), testing::SourceResolver());
  const std::string hash = ScenarioHash(before);
  testing::WriteText(dir / "plant_arm.yaml",
                     testing::Slurp(dir / "plant_arm.yaml") + "\n# edited: another plant\n");
  const Scenario after = LoadScenario((dir / "twin.yaml").string(), testing::SourceResolver());
  EXPECT_NE(ScenarioHash(after), hash);
}

// Item 3: resume checks every kept run's meta.json against suite.json, as merge does.
TEST(OutputSafety, ResumeRefusesAKeptRunOfAnotherScenario) {
  const FakeSuite s = Load(2), other = Load(2, 100);
  const fs::path base = testing::TempDir("resume_hash");
  RunInto(s, base / "out");
  RunInto(other, base / "other");
  // A run directory copied in from another suite with the same ids.
  const std::string id = s.runs[1].id;
  fs::remove_all(base / "out" / "runs" / id);
  fs::copy(base / "other" / "runs" / id, base / "out" / "runs" / id, fs::copy_options::recursive);
  const std::string e = ErrorOf([&] { RunInto(s, base / "out", Quiet(ExistingOutput::kResume)); });
  EXPECT_THAT(e, HasSubstr(id));
  EXPECT_THAT(e, HasSubstr("scenario_hash"));
}

// Item 4: a directory that merely has merge's old temporary name is the user's.
TEST(OutputSafety, MergeLeavesADirectoryNamedLikeItsTemporaryAlone) {
  const FakeSuite s = Load(2);
  const fs::path base = testing::TempDir("tmpname");
  RunInto(s, base / "c1", Quiet({}, 1, 2));
  RunInto(s, base / "c2", Quiet({}, 2, 2));
  fs::create_directories(base / "M.tmp-merge");
  testing::WriteText(base / "M.tmp-merge" / "keep.txt", "mine");
  MergeShards({base / "c1", base / "c2"}, base / "M", false);
  MergeShards({base / "c1", base / "c2"}, base / "M", true);
  EXPECT_EQ(testing::Slurp(base / "M.tmp-merge" / "keep.txt"), "mine");
  EXPECT_TRUE(fs::exists(base / "M" / "suite.json"));
}

// Item 5: a symlinked OUT/runs/ is refused by --resume (nothing written through it).
TEST(OutputSafety, ResumeRefusesASymlinkInTheOutput) {
  const FakeSuite s = Load(2);
  const fs::path base = testing::TempDir("resume_link");
  RunInto(s, base / "out");
  fs::rename(base / "out" / "runs", base / "elsewhere");
  fs::remove_all(base / "elsewhere" / s.runs[0].id);
  fs::create_directory_symlink(base / "elsewhere", base / "out" / "runs");
  const auto before = OutputTree(base / "elsewhere");
  const std::string e = ErrorOf([&] { RunInto(s, base / "out", Quiet(ExistingOutput::kResume)); });
  EXPECT_THAT(e, HasSubstr("symlink"));
  EXPECT_THAT(e, HasSubstr((base / "out" / "runs").string()));
  EXPECT_EQ(OutputTree(base / "elsewhere"), before);
}

// Item 5: merge refuses symlinks in a shard's runs instead of copying their targets.
TEST(OutputSafety, MergeRefusesSymlinksInAShard) {
  const FakeSuite s = Load(2);
  const fs::path base = testing::TempDir("merge_link");
  RunInto(s, base / "c1", Quiet({}, 1, 2));
  RunInto(s, base / "c2", Quiet({}, 2, 2));
  testing::WriteText(base / "secret.txt", "not for the output");
  const fs::path run = base / "c1" / "runs" / s.runs[0].id;
  fs::create_symlink(base / "secret.txt", run / "extra.txt");
  const std::string e = ErrorOf([&] { MergeShards({base / "c1", base / "c2"}, base / "M", false); });
  EXPECT_THAT(e, HasSubstr("symlink"));
  EXPECT_THAT(e, HasSubstr((run / "extra.txt").string()));
  EXPECT_FALSE(fs::exists(base / "M"));
}

// Item 6: while one suite --force writes into a directory, a second is refused with a clear
// message (it neither replaces nor mixes the first one's results).
TEST(OutputSafety, ASecondCommandOnAnOutputInUseIsRefused) {
  const FakeSuite s = Load(2);
  const fs::path base = testing::TempDir("lock");
  RunInto(s, base / "ref");
  RunInto(s, base / "out");
  int ready[2], go[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(go), 0);
  std::fflush(nullptr);
  const pid_t first = ::fork();
  if (first == 0) {
    // The first command: its first run waits (in its worker) until the test says go.
    ComponentFactory waiting = [&](const Scenario& sc) {
      if (sc.seed == s.runs[0].scenario.seed && sc.name == s.runs[0].scenario.name) {
        char c = 1;
        (void)!::write(ready[1], &c, 1);
        (void)!::read(go[0], &c, 1);
      }
      return testing::MakeFakeComponents(sc);
    };
    SuiteRunOptions o = Quiet(ExistingOutput::kOverwrite);
    o.validate_components = false;
    int code = 0;
    try {
      RunSuite(s.manifest, s.runs, waiting, base / "out", o);
    } catch (...) {
      code = 1;
    }
    ::_exit(code);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  for (const ExistingOutput e : {ExistingOutput::kOverwrite, ExistingOutput::kResume}) {
    const std::string why = ErrorOf([&] { RunInto(s, base / "out", Quiet(e)); });
    EXPECT_THAT(why, HasSubstr("in use"));
  }
  EXPECT_THAT(ErrorOf([&] { MergeShards({base / "ref"}, base / "out", true); }),
              HasSubstr("in use"));
  (void)!::write(go[1], &c, 1);
  int status = 0;
  ASSERT_EQ(::waitpid(first, &status, 0), first);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(OutputTree(base / "out"), OutputTree(base / "ref"));
  // Once it is done, the directory is free again.
  EXPECT_NO_THROW(RunInto(s, base / "out", Quiet(ExistingOutput::kOverwrite)));
}

}  // namespace
}  // namespace softmpc
