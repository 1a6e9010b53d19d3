#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "../experiments/fakes.h"
#include "../experiments/test_helpers.h"
#include "experiments/output.h"
#include "tests/common/output_fixtures.h"
#include "experiments/suite_runner.h"
#include "reports/gnuplot.h"
#include "reports/paper.h"
#include "reports/report.h"
#include "reports/sweep_plot.h"
#include "reports/workflow.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path RunFakeSuite(const fs::path& out, bool plots = true) {
  WorkflowOptions o;
  o.suite.quiet = true;
  o.suite.jobs = 2;
  o.report_options.plots = plots;
  RunSuiteFile(testing::TestData("fake_suite.yaml"), out, o, testing::SourceResolver(),
               testing::MakeFakeComponents);
  return out;
}

// The test list: a report killed at a dozen random points leaves the old report or the
// new one, complete (summary.csv, summary.md and summary.html of the same runs), never a
// summary.csv of the new runs beside a summary.md of the old.
TEST(Report, AKilledReportLeavesTheOldReportOrTheNewComplete) {
  const fs::path base = testing::TempDir("killreport");
  RunFakeSuite(base / "full", true);
  const auto new_tree = testing::OutputTree(base / "full");
  // The old report: written when only half the runs were there; then the rest came back.
  fs::copy(base / "full", base / "old", fs::copy_options::recursive);
  std::vector<fs::path> later;
  for (const auto& e : fs::directory_iterator(base / "old" / "runs"))
    if (later.size() < 4) later.push_back(e.path().filename());
  for (const auto& id : later) fs::remove_all(base / "old" / "runs" / id);
  ReportOptions o;  // with the plots: gnuplot runs between summary.md and summary.html
  WriteReport(base / "old", o);
  for (const auto& id : later)
    fs::copy(base / "full" / "runs" / id, base / "old" / "runs" / id, fs::copy_options::recursive);
  const auto old_tree = testing::OutputTree(base / "old");
  ASSERT_NE(old_tree, new_tree);
  fs::copy(base / "old", base / "out", fs::copy_options::recursive);
  // How long a report takes in a forked child, as the kills below see it (a scale for the kill
  // points, not a check).
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_FALSE(testing::KillAfter([&] { WriteReport(base / "out", o); }, std::chrono::seconds(60)));
  const auto whole = std::chrono::duration_cast<std::chrono::microseconds>(
      std::chrono::steady_clock::now() - t0);
  ASSERT_EQ(testing::OutputTree(base / "out"), new_tree);
  // A dozen points, one at random in each twelfth of the (10 % longer) duration.
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(0, 1);
  int killed = 0;
  for (int i = 0; i < 12; ++i) {
    fs::remove_all(base / "out");
    fs::copy(base / "old", base / "out", fs::copy_options::recursive);
    const std::chrono::microseconds delay(
        static_cast<long>((i + u(rng)) / 12 * 1.1 * static_cast<double>(whole.count())));
    SCOPED_TRACE(fmt::format("killed after {} us of about {} us", delay.count(), whole.count()));
    killed += testing::KillAfter([&] { WriteReport(base / "out", o); }, delay);
    const auto tree = testing::OutputTree(base / "out");
    EXPECT_TRUE(tree == old_tree || tree == new_tree)
        << tree.size() << " files, neither the old report nor the new";
  }
  EXPECT_GT(killed, 0);
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream ss(text);
  std::string l;
  while (std::getline(ss, l)) lines.push_back(l);
  return lines;
}

TEST(Report, SummaryCsvHasOneRowPerRunWithTheRunsMetrics) {
  const fs::path out = RunFakeSuite(testing::TempDir("r") / "suite", false);
  const auto lines = Lines(testing::Slurp(out / "summary.csv"));
  ASSERT_EQ(lines.size(), 1u + 8);
  EXPECT_EQ(
      lines[0],
      "scenario,controller,solver,plant,seed,run,samples,rmse_m,max_err_m,rmse_plane_m,max_err_plane_m,"
      "mean_lag_s,solve_ms_p50,solve_ms_p99,solve_ms_max,limit_violations,deadline_misses,"
      "fallbacks,"
      "min_clearance_m,obstacle_hits,contacts,corner_overshoot_m,path_ratio,plant_status,"
      "plant_failures,capped_solves,overruns,detections,false_detections,sweep,sweep_value,"
      "min_arm_clearance_m,arm_obstacle_hits,rmse_away_m");
  EXPECT_THAT(lines[1],
              ::testing::StartsWith("fake_circle,lead2,none,fake,1,fake_circle__lead2__fake__s1,"));
  // Each row carries what the run's own metrics.json says.
  const auto runs = LoadRuns(out);
  ASSERT_EQ(runs.size(), 8u);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const auto m =
        nlohmann::json::parse(testing::Slurp(out / "runs" / runs[i].id / "metrics.json"));
    EXPECT_DOUBLE_EQ(runs[i].metrics.rmse_m, m["rmse_m"].get<double>());
    EXPECT_THAT(lines[i + 1], HasSubstr(fmt::format(",{},", runs[i].metrics.rmse_m)));
  }
  // Square runs report a corner overshoot, circle runs a clearance (they have an obstacle).
  EXPECT_TRUE(std::isfinite(runs[0].metrics.min_clearance_m));
  EXPECT_TRUE(std::isnan(runs[0].metrics.corner_overshoot_m));
  EXPECT_TRUE(std::isfinite(runs[4].metrics.corner_overshoot_m));
}

// One hand-made run directory: the report reads the log and recomputes metrics from it.
// A swept suite's report: the value in summary.csv, sweep.csv with one row per value ×
// controller (seed means), and the plots' data with one block per controller in value order.
TEST(Report, SweptSuiteWritesTheMetricAgainstTheSweptValue) {
  const fs::path out = testing::TempDir("sweep") / "suite";
  WorkflowOptions o;
  o.suite.quiet = true;
  o.report_options.plot.arm_strips = false;
  RunSuiteFile(testing::TestData("fake_sweep.yaml"), out, o, testing::SourceResolver(),
               testing::MakeFakeComponents);
  const auto rows = Lines(testing::Slurp(out / "summary.csv"));
  ASSERT_EQ(rows.size(), 1u + 3);
  for (int i = 0; i < 3; ++i)
    EXPECT_THAT(rows[1 + i], HasSubstr(fmt::format(",rate_hz,{},", 10 << i)));
  const auto sweep = Lines(testing::Slurp(out / "sweep.csv"));
  ASSERT_EQ(sweep.size(), 1u + 3);
  EXPECT_EQ(sweep[0],
            "sweep,value,scenario,plant,controller,seeds,rmse_m,max_err_m,solve_ms_p99,"
            "deadline_misses,fallbacks");
  const std::vector<RunRecord> runs = LoadRuns(out);
  const std::vector<SweepPoint> points = SweepPoints(runs);
  ASSERT_EQ(points.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(points[i].value, 10 << i);
    EXPECT_EQ(points[i].seeds, 1);
    const auto it = std::find_if(runs.begin(), runs.end(), [&](const RunRecord& r) {
      return r.scenario.sweep_value == points[i].value;
    });
    ASSERT_NE(it, runs.end());
    EXPECT_EQ(points[i].rmse_m, it->metrics.rmse_m);
    EXPECT_THAT(sweep[1 + i], ::testing::StartsWith(fmt::format("rate_hz,{},fake_circle,fake,lead2,1,",
                                                                10 << i)));
  }
  // The fake tracker's error grows with the lookahead the sweep sets (1, 2, 4 steps): the
  // metric moves with the swept value, so the curve is not flat by construction.
  EXPECT_NE(points[0].rmse_m, points[2].rmse_m);
  const auto dat = Lines(testing::Slurp(out / "plots" / "sweep_fake_circle__fake.dat"));
  ASSERT_EQ(dat.size(), 3u);
  EXPECT_THAT(dat[0], ::testing::StartsWith("10 "));
  EXPECT_THAT(dat[2], ::testing::StartsWith("40 "));
  EXPECT_TRUE(fs::exists(out / "plots" / "sweep_fake_circle__fake_rmse.png"));
  EXPECT_TRUE(fs::exists(out / "plots" / "sweep_fake_circle__fake_solve.svg"));
  // The x axis says what was swept in words and units; the log y axis is labelled at 1, 2 and 5
  // of every decade the RMSEs span, those included.
  const std::string gp = testing::Slurp(out / "plots" / "sweep_fake_circle__fake_rmse.gp");
  EXPECT_THAT(gp, HasSubstr("set xlabel 'rate (Hz)'"));
  const auto tics = gp.find("set ytics (");
  ASSERT_NE(tics, std::string::npos) << gp;
  std::vector<double> labelled;
  std::stringstream list(gp.substr(tics + 11, gp.find(')', tics) - tics - 11));
  for (std::string v; std::getline(list, v, ',');) labelled.push_back(std::stod(v));
  for (const SweepPoint& p : points) {
    const double mm = 1e3 * p.rmse_m;
    EXPECT_LE(labelled.front(), mm);
    EXPECT_GE(labelled.back(), mm);
  }
  for (std::size_t i = 1; i < labelled.size(); ++i) EXPECT_LE(labelled[i] / labelled[i - 1], 2.5);
}

TEST(Report, SweepAxisLabelsAreWordsAndUnits) {
  EXPECT_EQ(SweepAxisLabel("rate_hz"), "rate (Hz)");
  EXPECT_EQ(SweepAxisLabel("lap_period_s"), "lap period (s)");
  EXPECT_EQ(SweepAxisLabel("horizon"), "horizon");
  EXPECT_EQ(SweepAxisLabel("controller.options.horizon"), "controller options horizon");
  EXPECT_EQ(SweepAxisLabel("valve_tau_ms"), "valve tau (ms)");
}

// Seeds are averaged, controllers kept apart, and the points sorted by controller, then value.
TEST(Report, SweepPointsAverageSeedsPerControllerAndValue) {
  std::vector<RunRecord> runs;
  auto rec = [&](const std::string& controller, double value, double rmse, int seed) {
    RunRecord r;
    r.scenario.name = "circle";
    r.scenario.plant.name = "cvode";
    r.scenario.controller.name = controller;
    r.scenario.sweep_name = "horizon";
    r.scenario.sweep_value = value;
    r.scenario.seed = seed;
    r.metrics.rmse_m = rmse;
    r.metrics.solve_ms_p99 = value;
    r.metrics.deadline_misses = seed;
    runs.push_back(r);
  };
  rec("mpc", 7, 0.002, 1);
  rec("qs", 7, 0.010, 1);
  rec("mpc", 3, 0.004, 1);
  rec("mpc", 7, 0.004, 2);
  rec("qs", 3, 0.020, 1);
  RunRecord unswept;
  unswept.scenario.name = "circle";
  runs.push_back(unswept);
  const std::vector<SweepPoint> p = SweepPoints(runs);
  ASSERT_EQ(p.size(), 4u);
  EXPECT_EQ(p[0].controller, "mpc");
  EXPECT_EQ(p[0].value, 3);
  EXPECT_EQ(p[1].value, 7);
  EXPECT_EQ(p[1].seeds, 2);
  EXPECT_DOUBLE_EQ(p[1].rmse_m, 0.003);
  EXPECT_EQ(p[1].deadline_misses, 3);
  EXPECT_EQ(p[2].controller, "qs");
  EXPECT_EQ(p[2].value, 3);
  EXPECT_DOUBLE_EQ(p[3].rmse_m, 0.010);
}

TEST(Report, MetricsAreRecomputedFromTheLogFile) {
  const fs::path dir = testing::TempDir("hand") / "runs" / "hand";
  fs::create_directories(dir);
  Scenario s = LoadScenario(testing::TestData("fake_circle.yaml"), testing::SourceResolver());
  s.obstacles.clear();
  s.metrics_skip_s = 0;
  s.duration_s = 0.4;  // 4 rows at 10 Hz: a complete run
  RunLog log;
  log.nq = 2;
  log.num_chambers = 3;
  for (int k = 0; k < 4; ++k) {
    LogRow r;
    r.time_s = 0.1 * k;
    r.ref = Eigen::Vector3d::Zero();
    r.tip = Eigen::Vector3d(k == 3 ? 0.04 : 0.0, 0, 0);  // one 4 cm error in 4 rows → RMSE 2 cm
    r.q = r.dq = Eigen::Vector2d::Zero();
    r.p_cmd = r.p_meas = Eigen::Vector3d::Constant(1000);
    r.solve_ms = 10 * (k + 1);
    r.status = "solved";
    log.rows.push_back(r);
  }
  WriteFileAtomic(dir / "log.csv", FormatLogCsv(log));
  WriteFileAtomic(dir / "meta.json", FormatJson({{"run_id", "hand"},
                                                 {"index", 0},
                                                 {"p_max_Pa", 65000},
                                                 {"scenario", ScenarioToJson(s)}}));
  const ReportResult r = WriteReport(dir.parent_path().parent_path(), ReportOptions{false, {}, {}});
  EXPECT_EQ(r.runs, 1);
  const auto lines = Lines(testing::Slurp(dir.parent_path().parent_path() / "summary.csv"));
  ASSERT_EQ(lines.size(), 2u);
  // rmse 0.02, max 0.04, plane the same, p50 of 10..40 = 25, p99 = 30 + 0.97·10, max 40.
  EXPECT_THAT(lines[1], HasSubstr(",4,0.02,0.04,0.02,0.04,"));
  EXPECT_THAT(lines[1], HasSubstr(",0.02,0.04,0,25,"));  // lag 0, p50 25
  EXPECT_THAT(lines[1], HasSubstr(",40,0,0,0,nan,0,0,nan,nan,ok,0,0,0"));
  EXPECT_NEAR(LoadRuns(dir).front().metrics.solve_ms_p99, 39.7, 1e-12);
}

// A run whose plant failed is shown as such in summary.md and summary.csv; a log the
// metrics cannot be computed from is refused by name instead of reported as NaN.
TEST(Report, PlantFailuresAreShownAndBadLogsRefused) {
  const fs::path base = testing::TempDir("fail");
  std::string yaml = testing::Slurp(testing::TestData("fake_circle.yaml"));
  yaml.replace(yaml.find("noise_m: 0.001"), 14, "noise_m: 0.001, fail_at_s: 2.0");
  testing::WriteText(base / "failing.yaml", yaml);
  WorkflowOptions o;
  o.suite.quiet = true;
  o.report_options.plots = false;
  const WorkflowResult r = RunScenarioFile((base / "failing.yaml").string(), base / "out", o,
                                           testing::SourceResolver(), testing::MakeFakeComponents);
  EXPECT_EQ(r.summary.plant_failures, 1);
  EXPECT_TRUE(r.reported);  // everything is written ...
  const std::string md = testing::Slurp(base / "out" / "summary.md");
  EXPECT_THAT(md, HasSubstr("1 of 1 runs did not complete"));
  EXPECT_THAT(md, HasSubstr("plant integrator_failure at t = 2 s of 5 s"));
  EXPECT_THAT(md, HasSubstr("| plant failures (runs) | 1 |"));
  const auto lines = Lines(testing::Slurp(base / "out" / "summary.csv"));
  ASSERT_EQ(lines.size(), 2u);
  // fakes: no checks; not swept; no whole-arm clearance (a fake arm), no hits
  EXPECT_THAT(lines[1], HasSubstr(",integrator_failure,1,0,0,-1,-1,,,nan,0,"));

  // A truncated log (rows lost, meta.json says ok) is an early end, not a short success.
  const fs::path ok = base / "ok";
  const WorkflowResult r2 =
      RunScenarioFile(testing::TestData("fake_circle.yaml"), ok, o, testing::SourceResolver(),
                      testing::MakeFakeComponents);
  ASSERT_EQ(r2.summary.plant_failures, 0);
  const fs::path run = ok / "runs" / LoadRuns(ok).front().id;
  const auto log_lines = Lines(testing::Slurp(run / "log.csv"));
  std::string cut;
  for (std::size_t i = 0; i < 11; ++i) cut += log_lines[i] + "\n";
  testing::WriteText(run / "log.csv", cut);
  EXPECT_THAT(LoadRuns(ok).front().plant_problem, HasSubstr("ended early: 10 of 50 rows"));

  // Header only, NaN, time going backwards: refused, naming the file.
  auto report_error = [&]() {
    try {
      WriteReport(ok, ReportOptions{false, {}, {}});
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("(reported)");
  };
  testing::WriteText(run / "log.csv", log_lines[0] + "\n");
  EXPECT_THAT(report_error(), HasSubstr((run / "log.csv").string() + ": the log has no rows"));
  std::string nan_log = log_lines[0] + "\n" + log_lines[1] + "\n";
  // Row 2 with ref_x_m (the second field) replaced by nan.
  const std::string& row = log_lines[2];
  const auto a = row.find(','), b = row.find(',', a + 1);
  nan_log += row.substr(0, a + 1) + "nan" + row.substr(b) + "\n";
  testing::WriteText(run / "log.csv", nan_log);
  EXPECT_THAT(report_error(), HasSubstr("log.csv:3: column ref_x_m"));
  testing::WriteText(run / "log.csv", log_lines[0] + "\n" + log_lines[2] + "\n" + log_lines[1] +
                                          "\n");
  EXPECT_THAT(report_error(), HasSubstr("log.csv:3: column time_s"));
}

TEST(Report, MarkdownPutsControllersSideBySide) {
  const fs::path out = RunFakeSuite(testing::TempDir("md") / "suite", false);
  const std::string md = testing::Slurp(out / "summary.md");
  EXPECT_THAT(md, HasSubstr("## fake_circle on fake"));
  EXPECT_THAT(md, HasSubstr("## fake_square on fake"));
  EXPECT_THAT(md, HasSubstr("| metric | lead2 | slow |"));
  EXPECT_THAT(md, HasSubstr("| runs (seeds) | 2 | 2 |"));
  EXPECT_THAT(md, HasSubstr("| rate (Hz) | 10 | 10 |"));  // each controller's own rate
  EXPECT_THAT(md, HasSubstr("| min clearance (mm) |"));
  EXPECT_THAT(md, HasSubstr("| corner overshoot (mm) |"));
  // The rate-limited controller tracks worse: its RMSE cell is larger.
  const auto runs = LoadRuns(out);
  EXPECT_GT(runs[2].metrics.rmse_m, runs[0].metrics.rmse_m);
  // Lengths in mm (summary.csv keeps metres): the first table's RMSE cell is lead2's mean.
  ASSERT_EQ(runs[0].id, "fake_circle__lead2__fake__s1");
  ASSERT_EQ(runs[1].id, "fake_circle__lead2__fake__s2");
  const double mm = 1e3 * 0.5 * (runs[0].metrics.rmse_m + runs[1].metrics.rmse_m);
  EXPECT_THAT(md, HasSubstr(fmt::format("| RMSE (mm) | {:.2f} |", mm)));
}

TEST(Report, PlotsArePngAndSvgWithObstaclesDrawn) {
  const fs::path out = RunFakeSuite(testing::TempDir("plots") / "suite", true);
  for (const char* stem : {"fake_circle__fake", "fake_square__fake"}) {
    for (const char* kind : {"xy", "error"}) {
      const fs::path png = out / "plots" / fmt::format("{}_{}.png", stem, kind);
      const fs::path svg = out / "plots" / fmt::format("{}_{}.svg", stem, kind);
      ASSERT_TRUE(fs::exists(png)) << png;
      const std::string p = testing::Slurp(png);
      EXPECT_EQ(p.substr(1, 3), "PNG");
      EXPECT_GT(p.size(), 5000u);
      EXPECT_THAT(testing::Slurp(svg), HasSubstr("<svg"));
    }
  }
  const std::string gp = testing::Slurp(out / "plots" / "fake_circle__fake.gp");
  EXPECT_THAT(gp, HasSubstr("set object 1 circle at -0.05,0 size 0.01"));
  EXPECT_THAT(gp, HasSubstr("title 'reference'"));
  EXPECT_THAT(gp, HasSubstr("title 'slow'"));
  // Two seeds per controller: the titles say which one the curves are.
  EXPECT_THAT(gp, ::testing::ContainsRegex("on fake, seed [0-9]+ \\(first of 2\\): tip path"));

  // Without gnuplot the tables are still written and the problem is reported.
  ReportOptions o;
  o.plot.gnuplot = "/nonexistent/gnuplot";
  const ReportResult r = WriteReport(out, o);
  EXPECT_FALSE(r.plots_ok);
  EXPECT_THAT(r.plot_problem, HasSubstr("/nonexistent/gnuplot"));
  EXPECT_TRUE(fs::exists(out / "summary.csv"));
}

// What the arm did, not only the tip: per scenario × plant the error (mm), z, the chamber
// pressures (kPa) against 0 and p_max, q and q̇, and the solve time; each controller keeps one
// colour in every plot of the figure.
TEST(Report, PlotsShowPressuresAgainstTheirLimitsJointsSolveTimeAndOneColourPerController) {
  const fs::path out = RunFakeSuite(testing::TempDir("armplots") / "suite", true);
  for (const char* kind : {"z", "pressure", "q", "solve"}) {
    const fs::path png = out / "plots" / fmt::format("fake_circle__fake_{}.png", kind);
    ASSERT_TRUE(fs::exists(png)) << png;
    EXPECT_EQ(testing::Slurp(png).substr(1, 3), "PNG");
    EXPECT_THAT(testing::Slurp(out / "plots" / fmt::format("fake_circle__fake_{}.svg", kind)),
                HasSubstr("<svg"));
  }
  const std::string gp = testing::Slurp(out / "plots" / "fake_circle__fake.gp");
  EXPECT_THAT(gp, HasSubstr("set ylabel 'tracking error (mm)'"));
  // The error plot shades what the metrics skip (when they skip anything); the solve-time plot is
  // on a log axis, so sub-ms solves and the period both read.
  const std::vector<RunRecord> runs = LoadRuns(out);
  ASSERT_FALSE(runs.empty());
  const double skip = runs.front().scenario.metrics_skip_s;
  EXPECT_EQ(gp.find("not scored (first") != std::string::npos, skip > 0) << skip;
  const auto solve = gp.find("solve time against the control period (log scale)");
  ASSERT_NE(solve, std::string::npos);
  EXPECT_LT(gp.rfind("set logscale y", solve), solve);
  EXPECT_NE(gp.find("unset logscale y", solve), std::string::npos);
  EXPECT_THAT(gp, HasSubstr("set ylabel 'pressure (kPa)'"));
  EXPECT_THAT(gp, HasSubstr(fmt::format("plot {} with lines lw 1 dt 3 lc rgb 'black' notitle, 0 with lines",
                                        testing::kFakePmax / 1e3)));
  // Every "lc rgb '<colour>' title '<controller>'" of the figure names one colour per controller,
  // and different controllers get different colours.
  std::map<std::string, std::set<std::string>> colours;
  const std::string tag = "lc rgb '";
  for (std::size_t at = gp.find(tag); at != std::string::npos; at = gp.find(tag, at + 1)) {
    const std::size_t c0 = at + tag.size(), c1 = gp.find('\'', c0);
    const std::string colour = gp.substr(c0, c1 - c0);
    const std::string title = " title '";
    if (gp.compare(c1 + 1, title.size(), title) != 0) continue;
    const std::size_t t0 = c1 + 1 + title.size(), t1 = gp.find('\'', t0);
    colours[gp.substr(t0, t1 - t0)].insert(colour);
  }
  std::set<std::string> used;
  for (const char* controller : {"lead2", "slow"}) {
    ASSERT_EQ(colours[controller].size(), 1u) << controller;
    used.insert(*colours[controller].begin());
  }
  EXPECT_EQ(used.size(), 2u);
}

// The plots' gnuplot scripts run side by side, at most `jobs` at once; a failing one names its
// reason and the others still run. (sh stands in for gnuplot: the pool runs `exe script`.)
TEST(Report, GnuplotPoolRunsScriptsSideBySideAndNamesAFailure) {
  const std::filesystem::path dir = testing::TempDir("gnuplot_pool");
  for (int i = 0; i < 6; ++i) {
    std::ofstream(dir / fmt::format("s{}.sh", i))
        << fmt::format("echo start >> trace\nsleep 0.3\necho end >> trace\n{}\n",
                       i == 2 ? "echo 'bad plot' >&2; exit 1" : fmt::format("touch done{}", i));
  }
  GnuplotPool pool("sh", 2);
  for (int i = 0; i < 6; ++i) pool.Start(dir, fmt::format("s{}.sh", i));
  std::string why;
  EXPECT_FALSE(pool.Finish(&why));
  EXPECT_EQ(pool.started(), 6);
  EXPECT_EQ(pool.finished(), 6);
  EXPECT_THAT(why, ::testing::HasSubstr("s2.sh' failed (exit status 1): bad plot"));
  for (int i = 0; i < 6; ++i)
    if (i != 2) EXPECT_TRUE(std::filesystem::exists(dir / fmt::format("done{}", i))) << i;
  // From the trace: never more than two at once, and two at once at some point.
  std::ifstream trace(dir / "trace");
  int running = 0, most = 0;
  for (std::string line; std::getline(trace, line);) {
    running += line == "start" ? 1 : -1;
    most = std::max(most, running);
  }
  EXPECT_EQ(running, 0);
  EXPECT_EQ(most, 2);
}

TEST(Report, InterruptedSuiteResumedHasTheSameSummary) {
  const fs::path base = testing::TempDir("resume");
  const fs::path whole = RunFakeSuite(base / "whole", false);
  // An interruption: three finished runs lost, one half-written run directory left behind.
  const fs::path cut = RunFakeSuite(base / "cut", false);
  const auto runs = LoadRuns(cut);
  for (int i : {1, 4, 6}) fs::remove_all(cut / "runs" / runs[i].id);
  fs::create_directories(cut / "runs" / (".tmp-" + runs[4].id));
  testing::WriteText(cut / "runs" / (".tmp-" + runs[4].id) / "log.csv", "time_s\n0\n");
  fs::remove(cut / "summary.csv");
  WorkflowOptions o;
  o.suite.quiet = true;
  o.suite.existing = ExistingOutput::kResume;
  o.report_options.plots = false;
  const WorkflowResult r = RunSuiteFile(testing::TestData("fake_suite.yaml"), cut, o,
                                        testing::SourceResolver(), testing::MakeFakeComponents);
  EXPECT_EQ(r.summary.skipped, 5);
  EXPECT_EQ(r.summary.completed, 3);
  EXPECT_EQ(testing::Slurp(cut / "summary.csv"), testing::Slurp(whole / "summary.csv"));
  EXPECT_EQ(testing::Slurp(cut / "summary.md"), testing::Slurp(whole / "summary.md"));
}

TEST(Report, BadScenarioInASuiteWritesNothing) {
  const fs::path dir = testing::TempDir("bad");
  testing::WriteText(dir / "bad.yaml",
                     testing::Slurp(testing::TestData("fake_circle.yaml")) + "speed: 3\n");
  testing::WriteText(dir / "suite.yaml", "scenarios: [bad.yaml]\n");
  WorkflowOptions o;
  o.suite.quiet = true;
  try {
    RunSuiteFile((dir / "suite.yaml").string(), dir / "out", o, testing::SourceResolver(),
                 testing::MakeFakeComponents);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), (dir / "bad.yaml").string());
    EXPECT_EQ(e.key(), "speed");
  }
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(Paper, ClaimsAreCheckedFromRunMetrics) {
  auto rec = [](const std::string& ctrl, const std::string& plant, double rmse, double overshoot,
                int viol) {
    RunRecord r;
    r.scenario.controller.name = ctrl;
    r.scenario.plant.name = plant;
    r.metrics.rmse_m = rmse;
    r.metrics.corner_overshoot_m = overshoot;
    r.metrics.limit_violations = viol;
    return r;
  };
  const std::vector<RunRecord> circle = {
      rec("robust_mpc", "cvode", 0.004, NAN, 0), rec("quasi_static", "cvode", 0.01, NAN, 0),
      rec("robust_mpc", "bullet", 0.006, NAN, 0), rec("quasi_static", "bullet", 0.01, NAN, 1)};
  const auto c = CheckClaims("circle", circle);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_TRUE(c[0].pass);  // 0.4 ≤ 0.5
  EXPECT_NEAR(c[0].value, 0.4, 1e-12);
  EXPECT_TRUE(c[1].pass);   // no violations on cvode
  EXPECT_FALSE(c[2].pass);  // 0.6 > 0.5
  EXPECT_FALSE(c[3].pass);  // a violation on bullet
  const auto sq = CheckClaims("square", {rec("robust_mpc", "cvode", 0.05, 0.004, 0),
                                         rec("robust_mpc", "cvode", 0.05, 0.006, 0)});
  EXPECT_FALSE(sq[0].pass);  // the worst seed counts
  EXPECT_NEAR(sq[0].value, 0.006, 1e-15);
  EXPECT_THAT(FormatClaims(sq), HasSubstr("**FAIL** square on cvode"));
}

// circle: the best MPC at 50 Hz against osc and inverse_dynamics at 50 Hz and their own rates;
// the lab's 15 Hz runs are not claimed against. Reported whichever way it comes out.
TEST(Paper, TheFiftyHertzClaimTakesTheBestMpcAgainstEachLabController) {
  auto rec = [](const std::string& ctrl, double rmse) {
    RunRecord r;
    r.scenario.controller.name = ctrl;
    r.scenario.plant.name = "cvode";
    r.metrics.rmse_m = rmse;
    return r;
  };
  const std::vector<RunRecord> runs = {
      rec("robust_mpc", 0.002),       rec("quasi_static", 0.01),   rec("robust_mpc_50hz", 0.003),
      rec("pressure_mpc_50hz", 0.0015), rec("osc", 0.002),           rec("osc_50hz", 0.001),
      rec("osc_15hz", 0.0001),        rec("inverse_dynamics", 0.004)};
  std::vector<ClaimCheck> lab;
  for (const auto& c : CheckClaims("circle", runs))
    if (c.claim.find("at 50 Hz") != std::string::npos) lab.push_back(c);
  ASSERT_EQ(lab.size(), 3u);  // osc, osc_50hz, inverse_dynamics; not osc_15hz
  EXPECT_THAT(lab[0].claim, HasSubstr("(pressure_mpc_50hz) RMSE <= osc RMSE"));
  EXPECT_TRUE(lab[0].pass);  // 1.5 mm ≤ 2 mm
  EXPECT_NEAR(lab[0].value, 0.75, 1e-12);
  EXPECT_THAT(lab[1].claim, HasSubstr("osc_50hz"));
  EXPECT_FALSE(lab[1].pass);  // 1.5 mm > 1 mm
  EXPECT_TRUE(lab[2].pass);
}

// robustness: each controller's RMSE under every mismatch over its own nominal one.
TEST(Paper, RobustnessNumbersSayWhichControllerDegradesLeast) {
  auto rec = [](const std::string& scenario, const std::string& ctrl, const std::string& plant,
                double rmse) {
    RunRecord r;
    r.scenario.name = scenario;
    r.scenario.controller.name = ctrl;
    r.scenario.plant.name = plant;
    r.metrics.rmse_m = rmse;
    return r;
  };
  const std::vector<RunRecord> runs = {
      rec("a", "osc", "cvode_nominal", 0.010),   rec("a", "osc", "cvode_stiff", 0.030),
      rec("a", "osc", "cvode_soft", 0.020),      rec("b", "osc", "cvode_nominal", 0.005),
      rec("b", "osc", "cvode_stiff", 0.005),     rec("a", "robust_mpc", "cvode_nominal", 0.002),
      rec("a", "robust_mpc", "cvode_stiff", 0.0022), rec("a", "robust_mpc", "cvode_soft", 0.0024)};
  const std::string md = FigureNumbers("robustness", runs);
  // osc: nominal median 7.5 mm; mismatched 30, 20, 5 mm (median 20, max 30); ratios 3, 2 (a) and
  // 1 (b): median 2, max 3.
  EXPECT_THAT(md, HasSubstr("| osc | 7.50 | 20.00 | 30.00 | 2.00 | 3.00 |"));
  EXPECT_THAT(md, HasSubstr("| robust_mpc | 2.00 | 2.30 | 2.40 | 1.15 | 1.20 |"));
}

// The faults claims: a fault its detector never saw, a detection no fault explains, or a run
// without checks (which cannot show it raised no false alarm) each fail their claim.
TEST(Paper, FaultClaimsNeedEveryFaultDetectedAndNoUnexplainedDetection) {
  auto rec = [](long detected, long false_detections) {
    RunRecord r;
    r.scenario.controller.name = "robust_mpc";
    r.scenario.plant.name = "cvode";
    r.scenario.faults.resize(2);
    r.faults = {{"nan_frames", 5, 5}, {"stuck_valve", 22, detected}};
    r.false_detections = false_detections;
    r.detections = 5 + std::max(0L, detected) + std::max(0L, false_detections);
    return r;
  };
  auto claim = [](const std::vector<ClaimCheck>& claims, const std::string& part) {
    for (const auto& c : claims)
      if (c.claim.find(part) != std::string::npos) return c;
    ADD_FAILURE() << "no claim '" << part << "'";
    return ClaimCheck{};
  };
  const auto good = CheckClaims("faults", {rec(16, 0)});
  EXPECT_TRUE(claim(good, "detected by the loop's checks").pass);
  EXPECT_TRUE(claim(good, "no fault explains").pass);
  const auto missed = CheckClaims("faults", {rec(0, 0)});
  EXPECT_FALSE(claim(missed, "detected by the loop's checks").pass);
  EXPECT_EQ(claim(missed, "detected by the loop's checks").value, 1);
  EXPECT_FALSE(claim(CheckClaims("faults", {rec(16, 3)}), "no fault explains").pass);
  EXPECT_FALSE(claim(CheckClaims("faults", {rec(-1, -1)}), "no fault explains").pass);
  EXPECT_FALSE(claim(CheckClaims("faults", {rec(-1, -1)}), "detected by the loop's checks").pass);
}

// The robustness claims: per scenario and plant, every offset-free MPC (not *_paper) no worse
// than quasi-static and path ratio ≤ 1.1; where the true plant can follow the reference statically
// below 90 % of p_max, the best MPC ≤ 3 mm and ≤ ½ quasi-static. The paper circle is reachable on
// the nominal arm (80 %) and not with the plant's actuation 20 % weaker.
TEST(Paper, RobustnessClaimsHoldUnreachableCasesOnlyToNoWorseThanTheBaseline) {
  auto rec = [](const std::string& ctrl, const std::string& plant, double actuation, double rmse,
                double path) {
    RunRecord r;
    r.scenario.name = "robust_circle";
    r.scenario.arm_file = std::string(SOFTMPC_SOURCE_DIR) + "/config/arms/sopra.yaml";
    r.scenario.reference.type = ReferenceType::kCircle;
    r.scenario.reference.centre_m = Eigen::Vector3d(0, 0, -0.26);
    r.scenario.reference.radius_m = 0.10;
    r.scenario.reference.period_s = 10;
    r.scenario.reference.turns = 2;
    r.scenario.controller.name = ctrl;
    r.scenario.plant.name = plant;
    r.scenario.plant.options = {{"mismatch", {{"actuation_scale", actuation}}}};
    r.metrics.rmse_m = rmse;
    r.metrics.path_ratio = path;
    return r;
  };
  const std::vector<RunRecord> runs = {
      // Reachable: the best MPC at 2 mm passes the 3 mm and ½ claims, robust_mpc's 1.2 path fails.
      rec("pressure_mpc", "matched", 1.0, 0.002, 1.01), rec("robust_mpc", "matched", 1.0, 0.005, 1.2),
      rec("robust_mpc_paper", "matched", 1.0, 0.05, 5.0), rec("quasi_static", "matched", 1.0, 0.006, 1.05),
      // Unreachable: 8 mm passes (no worse than quasi-static's 9 mm), no 3 mm claim.
      rec("pressure_mpc", "weak", 0.8, 0.008, 1.02), rec("quasi_static", "weak", 0.8, 0.009, 1.05)};
  const auto claims = CheckClaims("robustness", runs);
  auto find = [&](const std::string& plant, const std::string& part) -> const ClaimCheck* {
    for (const auto& c : claims)
      if (c.plant == "robust_circle on " + plant && c.claim.find(part) != std::string::npos) return &c;
    return nullptr;
  };
  ASSERT_NE(find("matched", "best MPC (pressure_mpc) RMSE <= 0.003 m"), nullptr);
  EXPECT_TRUE(find("matched", "best MPC (pressure_mpc) RMSE <= 0.003 m")->pass);
  EXPECT_TRUE(find("matched", "best MPC (pressure_mpc) RMSE <= 0.5")->pass);  // 2/6
  EXPECT_THAT(find("matched", "best MPC")->claim, HasSubstr("reachable (static peak 8"));
  EXPECT_FALSE(find("matched", "robust_mpc path_ratio")->pass);
  EXPECT_TRUE(find("matched", "robust_mpc RMSE <= quasi_static")->pass);  // 5 ≤ 6
  EXPECT_EQ(find("matched", "robust_mpc_paper"), nullptr);  // reported, not claimed
  EXPECT_EQ(find("weak", "best MPC"), nullptr);
  EXPECT_THAT(find("weak", "pressure_mpc RMSE <= quasi_static")->claim, HasSubstr("NOT reachable"));
  EXPECT_TRUE(find("weak", "pressure_mpc RMSE <= quasi_static")->pass);
  // A worse MPC on the unreachable plant fails.
  std::vector<RunRecord> worse = runs;
  worse[4].metrics.rmse_m = 0.010;
  EXPECT_FALSE([&] {
    for (const auto& c : CheckClaims("robustness", worse))
      if (c.plant == "robust_circle on weak" && c.claim.find("pressure_mpc RMSE <= quasi") == 0)
        return c.pass;
    return true;
  }());
}

// The sweep figures' claims, each on runs that pass and on runs built to break it.
TEST(Paper, SweepClaimsPassOnGoodCurvesAndFailOnRunsBuiltToBreakThem) {
  auto rec = [](const std::string& sweep, double value, const std::string& ctrl,
                const std::string& plant, double rmse, int misses = 0) {
    RunRecord r;
    r.scenario.name = "circle";
    r.scenario.sweep_name = sweep;
    r.scenario.sweep_value = value;
    r.scenario.controller.name = ctrl;
    r.scenario.plant.name = plant;
    r.metrics.rmse_m = rmse;
    r.metrics.deadline_misses = misses;
    r.metrics.solve_ms_p99 = 1.5;
    return r;
  };
  auto find = [](const std::vector<ClaimCheck>& claims, const std::string& plant,
                 const std::string& part) -> const ClaimCheck* {
    for (const auto& c : claims)
      if (c.plant == plant && c.claim.find(part) != std::string::npos) return &c;
    return nullptr;
  };
  // lap_time: robust_mpc at 10 s (1.5 mm) against quasi-static at 20 s (1.8 mm): passes; a
  // quasi-static that tracks better at 20 s than the MPC at 10 s fails it.
  std::vector<RunRecord> lap;
  for (double t : {5.0, 10.0, 20.0, 40.0}) {
    lap.push_back(rec("lap_s", t, "robust_mpc", "cvode", 0.015 / t));
    lap.push_back(rec("lap_s", t, "quasi_static", "cvode", 0.036 / t));
  }
  auto claims = CheckClaims("lap_time", lap);
  const ClaimCheck* c = find(claims, "cvode", "robust_mpc RMSE at lap 10 s <= quasi_static");
  ASSERT_NE(c, nullptr);
  EXPECT_TRUE(c->pass);
  EXPECT_NEAR(c->value, 0.0015 / 0.0018, 1e-12);
  auto broken = lap;
  for (auto& r : broken)
    if (r.scenario.controller.name == "quasi_static") r.metrics.rmse_m = 0.01 / r.scenario.sweep_value;
  EXPECT_FALSE(find(CheckClaims("lap_time", broken), "cvode", "lap 10 s")->pass);
  // Without the baseline's 20 s run the claim cannot be checked.
  broken = lap;
  broken.erase(broken.begin() + 5);  // quasi_static at 20 s
  EXPECT_FALSE(find(CheckClaims("lap_time", broken), "cvode", "lap 10 s")->applicable);
  // The lap period reaching 2 mm, interpolated: robust_mpc 0.015/t = 2 mm between 5 and 10 s
  // (3 → 1.5 mm: 5 + 5·(3 − 2)/(3 − 1.5) = 8.33 s); quasi_static 0.036/t: between 10 and 20 s
  // (3.6 → 1.8 mm: 10 + 10·1.6/1.8 = 18.9 s).
  const std::string numbers = FigureNumbers("lap_time", lap);
  EXPECT_THAT(numbers, HasSubstr("- robust_mpc on cvode: 8.3 s"));
  EXPECT_THAT(numbers, HasSubstr("- quasi_static on cvode: 18.9 s"));
  EXPECT_THAT(numbers, HasSubstr("| 10 | 1.50 / 1.50 / 0 | 3.60 / 1.50 / 0 |"));

  // rate: falling RMSE up to 50 Hz passes (100 Hz may rise); a 20 % rise at 30 Hz fails.
  std::vector<RunRecord> rate;
  const std::vector<double> rates = {10, 15, 30, 50, 100}, rmse = {3e-3, 2e-3, 1.8e-3, 1.85e-3, 4e-3};
  for (std::size_t i = 0; i < rates.size(); ++i)
    rate.push_back(rec("rate_hz", rates[i], "pressure_mpc", "bullet", rmse[i], i == 4 ? 7 : 0));
  claims = CheckClaims("rate", rate);
  c = find(claims, "bullet", "pressure_mpc RMSE ratio between consecutive rates up to 50 Hz");
  ASSERT_NE(c, nullptr);
  EXPECT_TRUE(c->pass);
  EXPECT_NEAR(c->value, 1.85 / 1.8, 1e-12);
  broken = rate;
  broken[2].metrics.rmse_m = 2.4e-3;
  EXPECT_FALSE(find(CheckClaims("rate", broken), "bullet", "consecutive rates")->pass);
  EXPECT_THAT(FigureNumbers("rate", rate), HasSubstr("| 100 | 4.00 / 1.50 / 7 |"));
  // ... and 100 Hz's 7 deadline misses fail the rate figure's deadline claim.
  c = find(claims, "bullet", "pressure_mpc deadline misses == 0 at every rate");
  ASSERT_NE(c, nullptr);
  EXPECT_FALSE(c->pass);
  EXPECT_EQ(c->value, 7);
  broken = rate;
  broken[4].metrics.deadline_misses = 0;
  EXPECT_TRUE(find(CheckClaims("rate", broken), "bullet", "deadline misses == 0")->pass);

  // horizon: no deadline miss at any N; one miss fails.
  std::vector<RunRecord> horizon = {rec("horizon", 7, "robust_mpc", "cvode", 1e-3),
                                    rec("horizon", 50, "robust_mpc", "cvode", 1e-3)};
  EXPECT_TRUE(find(CheckClaims("horizon", horizon), "cvode", "deadline misses")->pass);
  horizon[1].metrics.deadline_misses = 1;
  EXPECT_FALSE(find(CheckClaims("horizon", horizon), "cvode", "deadline misses")->pass);
}

// underactuated: with its own model every MPC within ½ quasi-static's RMSE; reported against
// the one-section model on the same plant.
TEST(Paper, UnderactuatedClaimComparesTheMpcWithItsOwnModelToQuasiStatic) {
  auto rec = [](const std::string& scenario, const std::string& ctrl, double rmse) {
    RunRecord r;
    r.scenario.name = scenario;
    r.scenario.controller.name = ctrl;
    r.scenario.plant.name = "cvode_4sections";
    r.metrics.rmse_m = rmse;
    return r;
  };
  std::vector<RunRecord> runs = {
      rec("underactuated_circle", "robust_mpc", 0.001), rec("underactuated_circle", "quasi_static", 0.004),
      rec("circle", "robust_mpc", 0.002), rec("circle", "quasi_static", 0.0041)};
  auto claims = CheckClaims("underactuated", runs);
  const ClaimCheck* c = nullptr;
  for (const auto& x : claims)
    if (x.claim.find("robust_mpc (underactuated_circle) RMSE <= 0.5 x quasi_static") == 0) c = &x;
  ASSERT_NE(c, nullptr);
  EXPECT_TRUE(c->pass);
  EXPECT_NEAR(c->value, 0.25, 1e-12);
  EXPECT_THAT(FigureNumbers("underactuated", runs),
              HasSubstr("- robust_mpc on cvode_4sections: 1.00 mm against 2.00 mm (ratio 0.50)"));
  runs[0].metrics.rmse_m = 0.003;  // an MPC that loses its model's advantage
  for (const auto& x : CheckClaims("underactuated", runs)) {
    if (x.claim.find("robust_mpc (underactuated_circle)") == 0) {
      EXPECT_FALSE(x.pass);
    }
  }
}

// The obstacle figures' claims: whole-arm clearance on CVODE, contact rows on Bullet, the MPC
// without obstacle terms entering, soft_mpc the more conservative away from the obstacles, path
// ratios; each fails on runs built to break it (e.g. an obstacle_mpc whose penalty weight is 0
// runs through the sphere as pressure_mpc does).
TEST(Paper, ObstacleClaimsNeedTheWholeArmClearAndTheUnawareMpcInside) {
  auto rec = [](const std::string& ctrl, const std::string& plant, double clearance, int contacts,
                double away, double path) {
    RunRecord r;
    r.scenario.controller.name = ctrl;
    r.scenario.plant.name = r.scenario.plant.type = plant;
    r.metrics.min_arm_clearance_m = clearance;
    r.metrics.contacts = contacts;
    r.metrics.rmse_away_m = away;
    r.metrics.path_ratio = path;
    return r;
  };
  const std::vector<RunRecord> good = {
      rec("obstacle_mpc", "cvode", 0.004, 0, 0.001, 1.05), rec("soft_mpc", "cvode", 0.01, 0, 0.012, 1.01),
      rec("pressure_mpc", "cvode", -0.02, 0, 0.0005, 1.0), rec("quasi_static", "cvode", -0.02, 0, 0.004, 1.06),
      rec("obstacle_mpc", "bullet", NAN, 0, 0.002, 1.1), rec("soft_mpc", "bullet", NAN, 0, 0.013, 1.02),
      rec("pressure_mpc", "bullet", NAN, 40, 0.001, 1.0)};
  auto get = [](const std::vector<ClaimCheck>& claims, const std::string& plant,
                const std::string& part) -> ClaimCheck {
    for (const auto& c : claims)
      if (c.plant == plant && c.claim.find(part) != std::string::npos) return c;
    ADD_FAILURE() << "no claim '" << part << "' on " << plant;
    return {};
  };
  auto claims = CheckClaims("obstacle", good);
  for (const auto& c : claims) EXPECT_TRUE(c.pass) << c.plant << ": " << c.claim;
  EXPECT_NEAR(get(claims, "cvode", "obstacle_mpc whole-arm clearance").value, 0.004, 1e-15);
  EXPECT_EQ(get(claims, "bullet", "soft_mpc keeps the arm out").value, 0);
  EXPECT_NEAR(get(claims, "cvode", "soft_mpc RMSE away from the obstacles >= obstacle_mpc").value,
              12, 1e-12);

  auto broken = good;
  broken[0].metrics.min_arm_clearance_m = -0.015;  // obstacle_mpc with weight 0: through it
  broken[4].metrics.contacts = 12;
  claims = CheckClaims("two_obstacles", broken);
  EXPECT_FALSE(get(claims, "cvode", "obstacle_mpc whole-arm clearance").pass);
  EXPECT_FALSE(get(claims, "bullet", "obstacle_mpc keeps the arm out").pass);
  broken = good;
  broken[2].metrics.min_arm_clearance_m = 0.003;  // the unaware MPC missed the sphere
  broken[6].metrics.contacts = 0;
  broken[1].metrics.rmse_away_m = 0.0009;  // soft_mpc tracking better than the penalised one
  broken[1].metrics.path_ratio = 1.3;
  claims = CheckClaims("obstacle", broken);
  EXPECT_FALSE(get(claims, "cvode", "pressure_mpc (no obstacle terms) enters").pass);
  EXPECT_FALSE(get(claims, "bullet", "pressure_mpc (no obstacle terms) touches").pass);
  EXPECT_FALSE(get(claims, "cvode", "soft_mpc RMSE away").pass);
  EXPECT_FALSE(get(claims, "cvode", "soft_mpc path_ratio <= 1.15").pass);
}

TEST(Paper, NarrowHoleClaimsNeedSoftMpcOutOfThePlateTrackingAndTheUnconstrainedOneOnIt) {
  auto rec = [](const std::string& ctrl, const std::string& plant, double clearance, int contacts,
                double rmse) {
    RunRecord r;
    r.scenario.controller.name = ctrl;
    r.scenario.plant.name = r.scenario.plant.type = plant;
    r.metrics.min_arm_clearance_m = clearance;
    r.metrics.contacts = contacts;
    r.metrics.rmse_m = rmse;
    return r;
  };
  // Two seeds of soft_mpc on CVODE: the worst clearance and the mean RMSE are checked.
  const std::vector<RunRecord> good = {
      rec("soft_mpc", "cvode", 0.010, 0, 0.0008), rec("soft_mpc", "cvode", 0.002, 0, 0.0012),
      rec("obstacle_mpc", "cvode", -0.017, 0, 0.0006), rec("pressure_mpc", "cvode", -0.017, 0, 0.0003),
      rec("soft_mpc", "bullet", 0.009, 0, 0.0016), rec("pressure_mpc", "bullet", -0.01, 25, 0.001)};
  auto get = [](const std::vector<ClaimCheck>& claims, const std::string& plant,
                const std::string& part) -> ClaimCheck {
    for (const auto& c : claims)
      if (c.plant == plant && c.claim.find(part) != std::string::npos) return c;
    ADD_FAILURE() << "no claim '" << part << "' on " << plant;
    return {};
  };
  auto claims = CheckClaims("narrow_hole", good);
  // Per plant: soft_mpc out and tracking, pressure_mpc on the plate, the limits of every figure.
  EXPECT_EQ(claims.size(), 8u);
  for (const auto& c : claims) EXPECT_TRUE(c.pass) << c.plant << ": " << c.claim;
  EXPECT_NEAR(get(claims, "cvode", "soft_mpc whole-arm clearance from the plate").value, 0.002, 1e-15);
  EXPECT_NEAR(get(claims, "cvode", "soft_mpc RMSE <= 0.005 m").value, 0.001, 1e-15);
  EXPECT_EQ(get(claims, "bullet", "pressure_mpc (no obstacle terms) touches the plate").value, 25);

  auto broken = good;
  broken[1].metrics.min_arm_clearance_m = -0.001;  // one seed's connector on the rim
  broken[4].metrics.contacts = 3;
  broken[4].metrics.rmse_m = 0.02;  // kept out by not following the circle
  broken[3].metrics.min_arm_clearance_m = 0.001;  // the hole wide enough for the unconstrained one
  broken[5].metrics.contacts = 0;
  claims = CheckClaims("narrow_hole", broken);
  EXPECT_FALSE(get(claims, "cvode", "soft_mpc whole-arm clearance").pass);
  EXPECT_FALSE(get(claims, "bullet", "soft_mpc keeps the arm out of the plate").pass);
  EXPECT_FALSE(get(claims, "bullet", "soft_mpc RMSE").pass);
  EXPECT_FALSE(get(claims, "cvode", "pressure_mpc (no obstacle terms) enters the plate").pass);
  EXPECT_FALSE(get(claims, "bullet", "pressure_mpc (no obstacle terms) touches").pass);
  EXPECT_TRUE(CheckClaims("narrow_hole", {}).empty());
}

}  // namespace
}  // namespace softmpc
