// The suite's forked workers (SuiteRunOptions::processes): a worker that really crashes (a
// SIGSEGV, an abort, an _exit without a word) fails only its own run while the others complete
// with their outputs intact; workers die with a suite process that is SIGKILLed
// (PR_SET_PDEATHSIG); a signal delivered to the suite while it waits for its workers does not
// make it abandon the suite.
#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <set>
#include <thread>

#include "experiments/suite_runner.h"
#include "fakes.h"
#include "test_helpers.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::TreeContents;

std::vector<RunSpec> LoadRuns() {
  const SuiteSpec spec =
      LoadSuite(testing::TestData("fake_suite.yaml"), testing::SourceResolver());
  return ExpandSuite(spec, testing::SourceResolver());
}

SuiteRunOptions Processes(int jobs) {
  SuiteRunOptions o;
  o.jobs = jobs;
  o.quiet = true;
  o.processes = true;
  return o;
}

// Entries of OUT/runs: finished run directories and .tmp- leftovers.
std::set<std::string> RunEntries(const fs::path& out) {
  std::set<std::string> s;
  for (const auto& e : fs::directory_iterator(out / "runs")) s.insert(e.path().filename().string());
  return s;
}

// The crashing workers would write core files; none are wanted from a test.
struct NoCoreDumps {
  rlimit saved{};
  NoCoreDumps() {
    getrlimit(RLIMIT_CORE, &saved);
    rlimit none{0, saved.rlim_max};
    setrlimit(RLIMIT_CORE, &none);
  }
  ~NoCoreDumps() { setrlimit(RLIMIT_CORE, &saved); }
};

TEST(Workers, ACrashingWorkerFailsOnlyItsRunAndTheOtherRunsAreIntact) {
  const NoCoreDumps no_cores;
  const fs::path base = testing::TempDir("crash");
  std::vector<RunSpec> clean = LoadRuns();
  ASSERT_EQ(clean.size(), 8u);
  RunSuite(SuiteManifest("fake_suite", "fake_suite.yaml", clean), clean,
           testing::MakeFakeComponents, base / "whole", Processes(2));

  std::vector<RunSpec> runs = LoadRuns();
  const std::map<int, std::string> crash = {{1, "segv"}, {4, "abort"}, {6, "exit"}};
  for (const auto& [i, how] : crash) {
    runs[i].scenario.plant.options["crash_at_s"] = 1.0;  // mid-run: 1 s of 3
    runs[i].scenario.plant.options["crash"] = how;
  }
  const fs::path out = base / "crashed";
  const SuiteRunSummary sum = RunSuite(SuiteManifest("fake_suite", "fake_suite.yaml", runs), runs,
                                       testing::MakeFakeComponents, out, Processes(2));
  EXPECT_EQ(sum.total, 8);
  EXPECT_EQ(sum.failed, 3);
  EXPECT_EQ(sum.completed, 5);
  EXPECT_EQ(sum.plant_failures, 0);
  const std::map<std::string, std::string> why = {
      {"segv", fmt::format("worker process killed by signal {}", SIGSEGV)},
      {"abort", fmt::format("worker process killed by signal {}", SIGABRT)},
      {"exit", "worker exited with status 3"}};
  for (const auto& [i, how] : crash) {
    SCOPED_TRACE(how);
    const fs::path failed = out / "failed" / (runs[i].id + ".txt");
    ASSERT_TRUE(fs::exists(failed));
    EXPECT_THAT(testing::Slurp(failed), HasSubstr(why.at(how)));
    EXPECT_FALSE(fs::exists(out / "runs" / runs[i].id));  // no partial run passes for finished
  }
  // The other five: exactly the directories of the suite run without crashes, and nothing else
  // under runs/ (no leftover .tmp- directory or error file).
  std::set<std::string> expected;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (crash.count(static_cast<int>(i))) continue;
    expected.insert(runs[i].id);
    EXPECT_EQ(TreeContents(out / "runs" / runs[i].id), TreeContents(base / "whole" / "runs" / runs[i].id))
        << runs[i].id;
  }
  EXPECT_EQ(RunEntries(out), expected);
}

// Direct children of `parent`, from /proc/<pid>/stat (field 4, after the parenthesised name).
std::vector<pid_t> ChildrenOf(pid_t parent) {
  std::vector<pid_t> kids;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(e.path() / "stat");
    std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto close = stat.rfind(')');
    if (close == std::string::npos) continue;
    char state = 0;
    int ppid = 0;
    if (std::sscanf(stat.c_str() + close + 1, " %c %d", &state, &ppid) == 2 && ppid == parent)
      kids.push_back(static_cast<pid_t>(std::stoi(name)));
  }
  return kids;
}

// A suite process SIGKILLed in the middle of long runs takes its workers with it. This test
// process becomes a child subreaper so that the orphaned workers are re-parented to it and their
// end can be observed: each must be reaped, killed by SIGKILL (the death signal), within the
// deadline, while its run would have needed 15 s more.
TEST(Workers, WorkersDieWithASuiteProcessThatIsKilled) {
  const std::vector<RunSpec> runs = LoadRuns();
  const fs::path out = testing::TempDir("orphans") / "out";
  ASSERT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  const pid_t suite = fork();
  ASSERT_GE(suite, 0);
  if (suite == 0) {
    testing::g_fake_sleep_ms = 500;  // 30 steps per run → 15 s per run
    try {
      RunSuite(SuiteManifest("fake_suite", "fake_suite.yaml", runs), runs,
               testing::MakeFakeComponents, out, Processes(2));
    } catch (...) {
    }
    _exit(0);
  }
  std::vector<pid_t> workers;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (workers.size() < 2 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    workers = ChildrenOf(suite);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the workers are in their runs
  kill(suite, SIGKILL);
  int status = 0;
  ASSERT_EQ(waitpid(suite, &status, 0), suite);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  ASSERT_EQ(workers.size(), 2u) << "the suite did not start two workers";
  for (const pid_t w : workers) {
    SCOPED_TRACE(w);
    pid_t reaped = 0;
    int st = 0;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while ((reaped = waitpid(w, &st, WNOHANG)) == 0 && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    EXPECT_EQ(reaped, w) << "worker " << w << " outlived its suite";
    if (reaped == w) {
      // The death signal, or (had the suite died before the worker set it) the worker's own
      // check of its parent, which exits 1.
      EXPECT_TRUE((WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL) ||
                  (WIFEXITED(st) && WEXITSTATUS(st) == 1));
    } else {
      kill(w, SIGKILL);  // do not leave it behind
      waitpid(w, &st, 0);
    }
  }
  prctl(PR_SET_CHILD_SUBREAPER, 0);
  EXPECT_FALSE(fs::exists(out / "runs" / runs[0].id));  // no run had finished
}

void Ignore(int) {}

// A signal with a handler installed without SA_RESTART interrupts waitpid (EINTR); the suite
// waits again and completes every run (it used to stop waiting and return with runs not run).
TEST(Workers, ASignalWhileWaitingForWorkersDoesNotAbandonTheSuite) {
  const std::vector<RunSpec> runs = LoadRuns();
  const fs::path out = testing::TempDir("eintr") / "out";
  // Installed before the fork, so that the suite process has it from its first instruction.
  struct sigaction sa {}, saved {};
  sa.sa_handler = Ignore;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART
  ASSERT_EQ(sigaction(SIGUSR1, &sa, &saved), 0);
  const pid_t suite = fork();
  if (suite != 0) sigaction(SIGUSR1, &saved, nullptr);
  ASSERT_GE(suite, 0);
  if (suite == 0) {
    testing::g_fake_sleep_ms = 5;  // 30 steps per run → 0.15 s per run
    int code = 2;
    try {
      const SuiteRunSummary sum = RunSuite(SuiteManifest("fake_suite", "fake_suite.yaml", runs),
                                           runs, testing::MakeFakeComponents, out, Processes(2));
      code = sum.completed == 8 && sum.failed == 0 ? 0 : 10 + sum.completed;
    } catch (...) {
    }
    _exit(code);
  }
  int status = 0;
  pid_t done = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while ((done = waitpid(suite, &status, WNOHANG)) == 0 &&
         std::chrono::steady_clock::now() < deadline) {
    kill(suite, SIGUSR1);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (done != suite) {
    kill(suite, SIGKILL);
    waitpid(suite, &status, 0);
    FAIL() << "the suite did not finish";
  }
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "10 + completed runs, or 2 on an exception";
  for (const auto& r : runs) EXPECT_TRUE(fs::exists(out / "runs" / r.id / "metrics.json")) << r.id;
}

}  // namespace
}  // namespace softmpc
