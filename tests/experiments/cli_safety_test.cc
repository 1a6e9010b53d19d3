// Bad command lines through the softmpc binary: each command line below lost data, crashed,
// ran for ever or printed a library message before the fix.
#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <nlohmann/json.hpp>

#include "test_helpers.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

struct Result {
  int code = -1;
  bool signalled = false;
  std::string out, err;
};

Result Softmpc(const std::string& args, const fs::path& tmp) {
  const fs::path out = tmp / "stdout.txt", err = tmp / "stderr.txt";
  // `timeout` so that a command that would run for ever fails the test instead of hanging it.
  const std::string cmd = fmt::format("timeout -s KILL 120 {}/bin/softmpc {} >{} 2>{}",
                                      SOFTMPC_BINARY_DIR, args, out.string(), err.string());
  const int status = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.signalled = r.code >= 128;  // the shell reports a signalled child as 128 + signal
  r.out = testing::Slurp(out);
  r.err = testing::Slurp(err);
  return r;
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? s : s.replace(at, from.size(), to);
}

const std::string kArm = testing::SourceDir() + "/config/arms/sopra.yaml";

TEST(CliSafety, ForceDoesNotDeleteADirectorySoftmpcDidNotWrite) {
  const fs::path dir = testing::TempDir("cli");
  fs::create_directories(dir / "mine");
  testing::WriteText(dir / "mine" / "notes.txt", "keep me");
  const Result r =
      Softmpc(fmt::format("run {} --out {} --force --quiet --no-plots",
                          testing::TestData("short_circle.yaml"), (dir / "mine").string()),
              dir);
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("not a softmpc output directory"));
  EXPECT_EQ(testing::Slurp(dir / "mine" / "notes.txt"), "keep me");
}

// Stiffness x0.3 with actuation x2: CVODE fails after about 2.5 s of 8 s. The run printed
// "done", exited 0 and showed "fallbacks 0"; only plant_status in summary.csv said it.
// Issue 31 item 1, the reproducer: a stray meta.json does not make a directory softmpc's.
TEST(CliSafety, ForceKeepsAFileBesideAStrayMetaJson) {
  const fs::path dir = testing::TempDir("cli");
  fs::create_directories(dir / "proj");
  testing::WriteText(dir / "proj" / "meta.json", "{}\n");
  testing::WriteText(dir / "proj" / "thesis.tex", "keep\n");
  const Result r = Softmpc(
      fmt::format("run {}/config/scenarios/circle.yaml --out {} --force --duration 2 -q --no-plots",
                  testing::SourceDir(), (dir / "proj").string()),
      dir);
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("thesis.tex"));
  EXPECT_EQ(testing::Slurp(dir / "proj" / "thesis.tex"), "keep\n");
}

// Issue 31 item 1: the scenario being run lies in the output directory; --force keeps it, and
// a foreign file anywhere in an output survives run, suite and merge with --force.
TEST(CliSafety, ForceKeepsTheCommandsInputsAndForeignFiles) {
  const fs::path dir = testing::TempDir("cli");
  const std::string scenario = testing::TestData("short_circle.yaml");
  const fs::path r2 = dir / "r2";
  ASSERT_EQ(Softmpc(fmt::format("run {} --out {} -q --no-plots", scenario, r2.string()), dir).code, 0);
  fs::copy_file(scenario, r2 / "my.yaml");
  const Result again = Softmpc(
      fmt::format("run {} --out {} --force -q --no-plots", (r2 / "my.yaml").string(), r2.string()),
      dir);
  EXPECT_NE(again.code, 0);
  EXPECT_THAT(again.err, HasSubstr("my.yaml"));
  EXPECT_TRUE(fs::exists(r2 / "my.yaml"));

  testing::WriteText(dir / "suite.yaml",
                     fmt::format("name: two\nscenarios: [{}]\nseeds: [1, 2]\n", scenario));
  const std::string suite = (dir / "suite.yaml").string();
  ASSERT_EQ(Softmpc(fmt::format("suite {} --out {} -q --no-plots", suite, (dir / "s").string()), dir).code, 0);
  for (const char* k : {"1/2", "2/2"})
    ASSERT_EQ(Softmpc(fmt::format("suite {} --out {}/c{} --shard {} -q", suite, dir.string(), k[0], k),
                      dir).code, 0);
  const std::string merge =
      fmt::format("merge --out {} {}/c1 {}/c2 --no-plots", (dir / "m").string(), dir.string(), dir.string());
  ASSERT_EQ(Softmpc(merge, dir).code, 0);
  struct Case { fs::path out; std::string command; };
  for (const Case& c : {Case{r2, fmt::format("run {} --out {} --force -q --no-plots", scenario, r2.string())},
                        Case{dir / "s", fmt::format("suite {} --out {} --force -q --no-plots", suite, (dir / "s").string())},
                        Case{dir / "m", merge + " --force"}}) {
    SCOPED_TRACE(c.command);
    fs::remove(r2 / "my.yaml");
    for (const auto& e : fs::directory_iterator(c.out / "runs")) {
      testing::WriteText(e.path() / "notes.txt", "mine");
      const Result r = Softmpc(c.command, dir);
      EXPECT_NE(r.code, 0);
      EXPECT_THAT(r.err, HasSubstr("notes.txt"));
      EXPECT_THAT(r.err, Not(HasSubstr("filesystem error")));
      EXPECT_EQ(testing::Slurp(e.path() / "notes.txt"), "mine");
      fs::remove(e.path() / "notes.txt");
    }
    EXPECT_EQ(Softmpc(c.command, dir).code, 0);
  }
}

TEST(CliSafety, APlantFailureExitsNonZeroAndIsShownEverywhere) {
  const fs::path dir = testing::TempDir("cli");
  std::string yaml = testing::Slurp(testing::TestData("short_circle.yaml"));
  yaml = Replace(yaml, "atol: 1.0e-8}",
                 "atol: 1.0e-8, mismatch: {stiffness_scale: 0.3, actuation_scale: 2.0}}");
  yaml = Replace(yaml, "duration_s: 3", "duration_s: 8");
  testing::WriteText(dir / "weak.yaml", yaml);
  const Result r = Softmpc(fmt::format("run {} --out {} --no-plots", (dir / "weak.yaml").string(),
                                       (dir / "out").string()),
                           dir);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_THAT(r.err, HasSubstr("plant integrator_failure at t = "));
  EXPECT_THAT(r.err, HasSubstr("PLANT FAILED"));
  EXPECT_THAT(r.err, HasSubstr("did not complete"));
  EXPECT_THAT(r.out, HasSubstr("1 of 1 runs did not complete"));
  const std::string md = testing::Slurp(dir / "out" / "summary.md");
  EXPECT_THAT(md, HasSubstr("| plant failures (runs) | 1 |"));
  const std::string csv = testing::Slurp(dir / "out" / "summary.csv");
  EXPECT_THAT(csv, HasSubstr("plant_status,plant_failures,capped_solves,overruns,detections,false_detections,sweep,sweep_value,"
                               "min_arm_clearance_m,arm_obstacle_hits,rmse_away_m\n"));
  EXPECT_THAT(csv, HasSubstr(",integrator_failure,1,"));
  // report and merge say it too.
  const Result rep = Softmpc(fmt::format("report {} --no-plots", (dir / "out").string()), dir);
  EXPECT_THAT(rep.err, HasSubstr("did not complete"));
  const Result merged = Softmpc(
      fmt::format("merge --out {} {} --no-plots", (dir / "m").string(), (dir / "out").string()),
      dir);
  EXPECT_EQ(merged.code, 3) << merged.err;
}

// The faults figure. Every fault against robust MPC, pressure-state MPC and
// quasi-static on CVODE and Bullet: no applied command outside its limits, no plant failure,
// every fault active and counted.
TEST(CliSafety, FaultsFigureRunsEveryFaultOnBothPlantsWithinLimits) {
  const fs::path dir = testing::TempDir("cli");
  const Result r = Softmpc(
      fmt::format("paper --only faults --out {} --no-plots --check -q", (dir / "p").string()), dir);
  EXPECT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_THAT(r.out, HasSubstr("# Figure: faults"));
  EXPECT_THAT(r.out, Not(HasSubstr("**FAIL**")));
  for (const char* plant : {"cvode", "bullet"}) {
    EXPECT_THAT(r.out,
                HasSubstr(fmt::format(
                    "**PASS** faults on {}: every injected fault active and counted", plant)));
    EXPECT_THAT(r.out, HasSubstr(fmt::format(
                           "**PASS** faults on {}: runs complete, no plant failure", plant)));
    EXPECT_THAT(r.out, HasSubstr(fmt::format(
                           "**PASS** faults on {}: applied-command limit violations == 0", plant)));
  }
  const auto meta = nlohmann::json::parse(testing::Slurp(
      dir / "p" / "faults" / "runs" / "faults__robust_mpc__bullet__s1" / "meta.json"));
  ASSERT_EQ(meta["faults"].size(), 7u);
  EXPECT_EQ(meta["faults"][0]["type"], "nan_frames");
  EXPECT_EQ(meta["faults"][0]["active_steps"], 5);  // 0.3 s at 15 Hz (t = 2.0 ... 2.267)
}

TEST(CliSafety, HugeCountsAreRefusedNotOverflowedOrRunForEver) {
  const fs::path dir = testing::TempDir("cli");
  const std::string good = testing::Slurp(testing::TestData("short_circle.yaml"));
  // duration_s beyond 2^31 steps ran one row (int overflow); 1e7 s ended in std::bad_alloc.
  testing::WriteText(dir / "long.yaml", Replace(good, "duration_s: 3", "duration_s: 2147483648"));
  Result r = Softmpc(
      fmt::format("run {} --out {} -q", (dir / "long.yaml").string(), (dir / "o1").string()), dir);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("'duration_s'"));
  EXPECT_THAT(r.err, HasSubstr("control steps"));
  testing::WriteText(dir / "big.yaml", Replace(good, "duration_s: 3", "duration_s: 1.0e7"));
  r = Softmpc(fmt::format("run {} --out {} -q", (dir / "big.yaml").string(), (dir / "o2").string()),
              dir);
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("exceeds the work limits"));
  EXPECT_THAT(r.err, HasSubstr("--allow-large"));
  EXPECT_THAT(r.err, HasSubstr("of compute"));
  EXPECT_FALSE(fs::exists(dir / "o2"));
  // A tiny plant step: too many plant steps.
  testing::WriteText(dir / "fine.yaml", Replace(good, "step_s: 0.02", "step_s: 1.0e-9"));
  r = Softmpc(
      fmt::format("run {} --out {} -q", (dir / "fine.yaml").string(), (dir / "o3").string()), dir);
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("plant steps"));
  // excite --duration 2.2e7 segfaulted (int sample count).
  r = Softmpc(
      fmt::format("excite --arm {} --duration 2.2e7 --out {}", kArm, (dir / "e.csv").string()),
      dir);
  EXPECT_FALSE(r.signalled) << r.err;
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("2.2e+09 samples, more than the 1e+08"));
  // Below the hard bound but beyond the work limit: refused with the estimate.
  r = Softmpc(
      fmt::format("excite --arm {} --duration 2e4 --out {}", kArm, (dir / "e.csv").string()), dir);
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("max_samples"));
  EXPECT_THAT(r.err, HasSubstr("--allow-large"));
  EXPECT_FALSE(fs::exists(dir / "e.csv"));
  // simulate --duration 1e12 and --dt 1e-12 ran for ever.
  r = Softmpc(fmt::format("simulate --arm {} --pressures 0,0,0,0,0,0 --duration 1e12", kArm), dir);
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("samples"));
  r = Softmpc(fmt::format("simulate --arm {} --pressures 0,0,0,0,0,0 --dt 1e-12", kArm), dir);
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("samples"));
  // paper --only "" ran every figure.
  r = Softmpc(fmt::format("paper --out {} --only ''", (dir / "p").string()), dir);
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("--only"));
  EXPECT_FALSE(fs::exists(dir / "p"));
}

TEST(CliSafety, BadValuesAreNamedByFileAndKeyWithoutLibraryMessages) {
  const fs::path dir = testing::TempDir("cli");
  const std::string good = testing::Slurp(testing::TestData("short_circle.yaml"));
  struct Case {
    const char* what;
    std::string yaml;
    const char* expect;
  };
  const std::vector<Case> cases = {
      {"sensor not a mapping", Replace(good, "atol: 1.0e-8}", "atol: 1.0e-8, sensor: abc}"),
       "'plant.options.sensor': expected a mapping"},
      {"duplicate key", good + "seed: 7\n",
       "'seed': duplicate key (line 9, column 1; first at line 8)"},
      {"absurd radius", Replace(good, "radius_m: 0.10", "radius_m: 4.0e9"),
       "'reference.radius_m': implausible"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    testing::WriteText(dir / "bad.yaml", c.yaml);
    const Result r = Softmpc(
        fmt::format("run {} --out {} -q", (dir / "bad.yaml").string(), (dir / "o").string()), dir);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_THAT(r.err, HasSubstr((dir / "bad.yaml").string()));
    EXPECT_THAT(r.err, HasSubstr(c.expect));
    EXPECT_THAT(r.err, Not(HasSubstr("json.exception")));
    EXPECT_FALSE(fs::exists(dir / "o"));
  }
  // Arm files: absurd but finite parameters, duplicate keys.
  const std::string arm = testing::Slurp(kArm);
  const std::vector<Case> arms = {
      {"segment 4e9 m", Replace(arm, "length_m: 0.125", "length_m: 4.0e9"),
       "'segments[0].length_m': implausible"},
      {"p_max 1e23", Replace(arm, "p_max_pa: 65000.0", "p_max_pa: 1.0e23"),
       "'p_max_pa': implausible"},
      {"dead time 40000 s", Replace(arm, "dead_time_s: 0.04", "dead_time_s: 40000"),
       "'valves.dead_time_s[0]': implausible"},
      {"1000 sections", Replace(arm, "sections: 1 ", "sections: 1000 "), "'segments[0].sections'"},
      {"duplicate", Replace(arm, "gravity_mps2: 9.81", "gravity_mps2: 9.81\ngravity_mps2: 1"),
       "'gravity_mps2': duplicate key"},
  };
  for (const auto& c : arms) {
    SCOPED_TRACE(c.what);
    testing::WriteText(dir / "arm.yaml", c.yaml);
    const Result r =
        Softmpc(fmt::format("model --arm {} --q 0,0,0,0", (dir / "arm.yaml").string()), dir);
    EXPECT_NE(r.code, 0);
    EXPECT_THAT(r.err, HasSubstr((dir / "arm.yaml").string()));
    EXPECT_THAT(r.err, HasSubstr(c.expect));
  }
}

// Issue 31 item 10: a file system call on a bad output path printed libstdc++'s
// "filesystem error: cannot create directories: Not a directory [DIR/plots]"; it is said as
// softmpc's error, with the path and the reason.
TEST(CliSafety, AFileSystemErrorIsSaidWithThePathNotTheLibrarysText) {
  const fs::path dir = testing::TempDir("cli_fs");
  ASSERT_EQ(Softmpc(fmt::format("run {} --out {} --quiet --no-plots",
                                testing::TestData("short_circle.yaml"), (dir / "r").string()),
                    dir)
                .code,
            0);
  // A file where report puts its plots directory.
  testing::WriteText(dir / "r" / "plots", "not a directory");
  const Result r = Softmpc(fmt::format("report {}", (dir / "r").string()), dir);
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, Not(HasSubstr("filesystem error")));
  EXPECT_THAT(r.err, HasSubstr("cannot create directories '" + (dir / "r" / "plots").string() +
                               "': Not a directory"));
}

// What `softmpc report` writes into an output (its plots) is in softmpc's record, so a later
// --force replaces it: it was called foreign ("holds what softmpc did not write: plots/, ...").
TEST(CliSafety, WhatReportWroteIsReplacedByForce) {
  const fs::path dir = testing::TempDir("cli_report_force");
  const std::string run = fmt::format("run {} --out {} --quiet --no-plots",
                                      testing::TestData("short_circle.yaml"), (dir / "r").string());
  ASSERT_EQ(Softmpc(run, dir).code, 0);
  const Result report = Softmpc(fmt::format("report {}", (dir / "r").string()), dir);
  ASSERT_EQ(report.code, 0) << report.err;
  ASSERT_TRUE(fs::is_directory(dir / "r" / "plots"));
  const Result again = Softmpc(run + " --force", dir);
  EXPECT_EQ(again.code, 0) << again.err;
  EXPECT_THAT(again.err, Not(HasSubstr("did not write")));
}

TEST(CliSafety, IdentifyRefusesPhysicallyImpossiblePressures) {
  const fs::path dir = testing::TempDir("cli");
  const std::string log = testing::Slurp(testing::SourceDir() + "/data/sopra/valve_step_log.csv");
  // The third data line's first measured pressure (mbar) set to 1e308 / 1e30: a segfault and a
  // garbage fit before.
  for (const char* value : {"1e308", "1e30", "-3e7"}) {
    SCOPED_TRACE(value);
    std::vector<std::string> lines;
    std::stringstream ss(log);
    for (std::string l; std::getline(ss, l);) lines.push_back(l);
    std::string& row = lines[3];
    std::size_t comma = 0;
    for (int i = 0; i < 7; ++i) comma = row.find(',', comma) + 1;  // p_meas[0] is field 8
    const std::size_t end = row.find(',', comma);
    row = row.substr(0, comma) + " " + value + row.substr(end);
    std::string text;
    for (const auto& l : lines) text += l + "\n";
    testing::WriteText(dir / "log.csv", text);
    const Result r = Softmpc(fmt::format("identify --arm {} --log {} --fit pressure --out {}", kArm,
                                         (dir / "log.csv").string(), (dir / "fit.yaml").string()),
                             dir);
    EXPECT_FALSE(r.signalled) << r.err;
    EXPECT_NE(r.code, 0);
    EXPECT_THAT(r.err, HasSubstr((dir / "log.csv").string() + ":4"));
    EXPECT_THAT(r.err, HasSubstr("outside the physical range"));
    EXPECT_FALSE(fs::exists(dir / "fit.yaml"));
  }
}

}  // namespace
}  // namespace softmpc
