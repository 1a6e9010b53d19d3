// The softmpc command line end to end: exit codes, messages and what is (not) left on disk.
#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>

#include "test_helpers.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

struct Result {
  int code = -1;
  std::string out, err;
};

// Runs the softmpc binary with args (each already shell-safe), capturing stdout and stderr.
Result Softmpc(const std::string& args, const fs::path& tmp) {
  const fs::path out = tmp / "stdout.txt", err = tmp / "stderr.txt";
  const std::string cmd = fmt::format("{}/bin/softmpc {} >{} 2>{}", SOFTMPC_BINARY_DIR, args,
                                      out.string(), err.string());
  const int status = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = testing::Slurp(out);
  r.err = testing::Slurp(err);
  return r;
}

TEST(Cli, BadScenarioFilesFailWithTheirMessageAndLeaveNothing) {
  const fs::path dir = testing::TempDir("cli");
  const std::string good = testing::Slurp(testing::TestData("short_circle.yaml"));
  struct Case {
    const char* what;
    std::string yaml;
    const char* expect;  // in stderr
  };
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    return s.replace(s.find(from), from.size(), to);
  };
  const std::vector<Case> cases = {
      {"unknown key", good + "colour: red\n", "'colour': unknown key"},
      {"wrong type", replace("rate_hz: 15", "rate_hz: fast"),
       "'controller.rate_hz': expected a number"},
      {"bad reference", replace("type: circle", "type: spiral"),
       "'reference.type': unknown value 'spiral'"},
      {"missing key", replace("duration_s: 3\n", "") + "reference2: 1\n",
       "'reference2': unknown key"},
      {"unknown controller", replace("quasi_static", "fuzzy"),
       "'controller.type': unknown controller type 'fuzzy'"},
      {"unknown plant", replace("type: cvode", "type: mujoco"),
       "'plant.type': unknown plant type 'mujoco'"},
      {"bad plant option", replace("rtol: 1.0e-6", "rtol: 1.0e-6, colour: 1"), "colour"},
      {"bad controller option", replace("rate_hz: 15}", "rate_hz: 15, options: {gain: x}}"),
       "gain"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    const fs::path file = dir / "bad.yaml";
    testing::WriteText(file, c.yaml);
    const fs::path out = dir / "out";
    const Result r = Softmpc(fmt::format("run {} --out {}", file.string(), out.string()), dir);
    EXPECT_NE(r.code, 0);
    EXPECT_THAT(r.err, HasSubstr(file.string()));
    EXPECT_THAT(r.err, HasSubstr(c.expect));
    EXPECT_FALSE(fs::exists(out)) << "partial output left behind";
  }
  const Result missing = Softmpc(
      fmt::format("run {} --out {}", (dir / "none.yaml").string(), (dir / "o").string()), dir);
  EXPECT_EQ(missing.code, 2);
  EXPECT_THAT(missing.err, HasSubstr("file not found"));
}

TEST(Cli, RunWritesLogMetaAndReportAndRefusesToOverwrite) {
  const fs::path dir = testing::TempDir("cli");
  const fs::path out = dir / "out";
  const std::string run =
      fmt::format("run {} --out {} --quiet", testing::TestData("short_circle.yaml"), out.string());
  const Result r = Softmpc(run, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("## short_circle on cvode"));
  EXPECT_THAT(r.out, HasSubstr("| metric | quasi_static |"));
  const fs::path run_dir = out / "runs" / "short_circle__quasi_static__cvode__s5";
  EXPECT_TRUE(fs::exists(run_dir / "log.csv"));
  EXPECT_TRUE(fs::exists(out / "summary.csv"));
  EXPECT_TRUE(fs::exists(out / "plots" / "short_circle__cvode_xy.png"));
  const auto meta = nlohmann::json::parse(testing::Slurp(run_dir / "meta.json"));
  EXPECT_EQ(meta["seed"], 5);
  EXPECT_EQ(meta["plant"], "cvode");
  EXPECT_NE(meta["build"]["git_revision"], "");
  const std::string csv = testing::Slurp(run_dir / "log.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 45);  // 3 s at 15 Hz

  const Result again = Softmpc(run, dir);
  EXPECT_NE(again.code, 0);
  EXPECT_THAT(again.err, HasSubstr("--force"));
  EXPECT_EQ(testing::Slurp(run_dir / "log.csv"), csv);  // untouched
  EXPECT_EQ(Softmpc(run + " --force --no-plots", dir).code, 0);
}

TEST(Cli, BadCommandLinesAreRefused) {
  const fs::path dir = testing::TempDir("cli");
  const std::string suite = testing::TestData("fake_suite.yaml");
  EXPECT_NE(
      Softmpc(fmt::format("suite {} --out {} --shard 3/2", suite, (dir / "o").string()), dir).code,
      0);
  EXPECT_NE(
      Softmpc(fmt::format("suite {} --out {} --jobs 0", suite, (dir / "o").string()), dir).code, 0);
  const Result only =
      Softmpc(fmt::format("paper --out {} --only nonsense", (dir / "p").string()), dir);
  EXPECT_NE(only.code, 0);
  EXPECT_THAT(only.err, HasSubstr("unknown figure 'nonsense'"));
  EXPECT_FALSE(fs::exists(dir / "o"));
  EXPECT_FALSE(fs::exists(dir / "p"));
  const Result merge = Softmpc(
      fmt::format("merge --out {} {}", (dir / "m").string(), (dir / "nothing").string()), dir);
  EXPECT_NE(merge.code, 0);
  EXPECT_THAT(merge.err, HasSubstr("no suite.json"));
}

}  // namespace
}  // namespace softmpc
