// Recorded references (reference: {type: recorded, file, time_column, columns}) and runs started
// from a log (initial: {from_log: F}): reading, interpolation, refusals, the JSON round trip and
// the hash, and closed loops through the runner with the real plants and controllers.
#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include "common/config_error.h"
#include "experiments/components.h"
#include "experiments/reference.h"
#include "experiments/runner.h"
#include "experiments/scenario.h"
#include "identification/log.h"
#include "test_helpers.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;
using testing::SourceDir;
using testing::SourceResolver;
using testing::TempDir;
using testing::WriteText;

const std::string kLog6 = SourceDir() + "/data/sopra/MPC_logger_6.csv";

// A scenario document (the fake-free real components: cvode, quasi_static) with `reference`.
json Doc(const json& reference, double duration_s = 1) {
  return json{{"name", "recorded"},
              {"arm", SourceDir() + "/config/arms/sopra.yaml"},
              {"plant", {{"type", "cvode"}, {"step_s", 0.01}}},
              {"controller", {{"type", "quasi_static"}, {"rate_hz", 15}}},
              {"reference", reference},
              {"duration_s", duration_s}};
}

json Recorded(const fs::path& file, const std::string& time = "t",
              const std::vector<std::string>& columns = {"x", "y", "z"}) {
  return json{
      {"type", "recorded"}, {"file", file.string()}, {"time_column", time}, {"columns", columns}};
}

Scenario Parse(const json& doc, const fs::path& dir) {
  return ParseScenario(doc, (dir / "scenario.yaml").string(), SourceResolver());
}

ReferenceSpec Circle() {
  ReferenceSpec c;
  c.type = ReferenceType::kCircle;
  c.centre_m = Eigen::Vector3d(0, 0, -0.26);
  c.radius_m = 0.10;
  c.period_s = 10;
  c.turns = 1;
  return c;
}

// The reference sampled every h from 0 to its end time, as CSV: time, x, y, z, and a column
// the reader must ignore.
void WriteSampled(const Reference& ref, double h, const fs::path& file) {
  std::string text = "time_s, ignored, px, py, pz\n";
  const int n = static_cast<int>(std::round(ref.EndTime() / h));
  for (int k = 0; k <= n; ++k) {
    const double t = k * h;
    const Eigen::Vector3d p = ref.At(t);
    text += fmt::format("{:.17g}, status_ok, {:.17g}, {:.17g}, {:.17g}\n", t, p.x(), p.y(), p.z());
  }
  WriteText(file, text);
}

constexpr double kStep = 0.01;  // the CSV's sampling interval, s

// Linear interpolation of a circle sampled every h misses it by at most the sagitta of a chord,
// R (1 − cos(ωh/2)) ≤ R (ωh)² / 8 (4.9e-7 m here); nearest-neighbour would miss by up to
// R ω h / 2 (3.1e-3 m).
double InterpolationBound(const ReferenceSpec& c) {
  const double omega = 2 * std::numbers::pi / c.period_s;
  return c.radius_m * std::pow(omega * kStep, 2) / 8;
}

TEST(RecordedReference, ASampledCircleReadsBackAsTheCircle) {
  const fs::path dir = TempDir("circle");
  const Reference circle(Circle());
  WriteSampled(circle, kStep, dir / "circle.csv");
  const Scenario s = Parse(Doc(Recorded(dir / "circle.csv", "time_s", {"px", "py", "pz"})), dir);
  ASSERT_EQ(s.reference.type, ReferenceType::kRecorded);
  const Reference recorded(s.reference);
  EXPECT_DOUBLE_EQ(recorded.EndTime(), circle.EndTime());
  const double bound = InterpolationBound(Circle());
  double worst = 0;
  for (double t = 0; t <= circle.EndTime(); t += 0.0007)
    worst = std::max(worst, (recorded.At(t) - circle.At(t)).norm());
  EXPECT_LE(worst, bound + 1e-12);
  EXPECT_GT(worst, 0.5 * bound);  // between the rows it is the chord, not the arc
  // The rows themselves are exact (written with 17 digits).
  for (double t : {0.0, 0.01, 2.5, 9.99, 10.0})
    EXPECT_LT((recorded.At(t) - circle.At(t)).norm(), 1e-15);
}

// The same closed loop on the circle and on the circle read back from its CSV: robust tube MPC
// on CVODE, 2 s. The references differ by at most the interpolation bound (4.9e-7 m); the closed
// loop is stable and its tip follows the reference with a gain of about one over the preview, so
// the tips may differ by about the bound; 4 times it (2e-6 m, measured 3e-7 m) leaves room for
// the solver's iterations taking another path, and is 500 times below the tracking error
// (~1 mm) any real difference in the reference would show.
TEST(RecordedReference, TheClosedLoopOnTheRecordedCircleIsTheCircle) {
  const fs::path dir = TempDir("loop");
  const Reference circle(Circle());
  WriteSampled(circle, kStep, dir / "circle.csv");
  json doc = Doc(json::object(), 2);
  doc["controller"] = {{"type", "robust_mpc"}, {"rate_hz", 15}};
  doc["plant"] = {
      {"type", "cvode"}, {"step_s", 0.01}, {"options", {{"rtol", 1e-6}, {"atol", 1e-8}}}};
  doc["reference"] = {{"type", "circle"},
                      {"centre_m", {0, 0, -0.26}},
                      {"radius_m", 0.1},
                      {"period_s", 10},
                      {"turns", 1}};
  const Scenario analytic = Parse(doc, dir);
  doc["reference"] = Recorded(dir / "circle.csv", "time_s", {"px", "py", "pz"});
  const Scenario recorded = Parse(doc, dir);
  auto run = [](const Scenario& s) {
    RunComponents c = DefaultComponentFactory()(s);
    return RunClosedLoop(s, c);
  };
  const RunResult a = run(analytic), b = run(recorded);
  ASSERT_EQ(a.log.rows.size(), 30u);
  ASSERT_EQ(b.log.rows.size(), a.log.rows.size());
  double ref_diff = 0, tip_diff = 0, travel = 0;
  for (std::size_t k = 0; k < a.log.rows.size(); ++k) {
    ref_diff = std::max(ref_diff, (a.log.rows[k].ref - b.log.rows[k].ref).norm());
    tip_diff = std::max(tip_diff, (a.log.rows[k].tip - b.log.rows[k].tip).norm());
    travel = std::max(travel, (a.log.rows[k].tip - a.log.rows[0].tip).norm());
  }
  EXPECT_LE(ref_diff, InterpolationBound(Circle()) + 1e-12);
  EXPECT_LT(tip_diff, 4 * InterpolationBound(Circle())) << "ref diff " << ref_diff;
  EXPECT_GT(travel, 0.05);  // the tip went round a fifth of the circle (0.118 m of chord)
  std::cout << "max |Δref| " << ref_diff << " m, max |Δtip| " << tip_diff << " m\n";
}

TEST(RecordedReference, HoldsTheFirstRowBeforeItAndTheLastAfterAndIsLinearBetween) {
  const fs::path dir = TempDir("hold");
  // The first time is 0.5 s: the run's t = 0 holds row 0 until then.
  WriteText(dir / "r.csv",
            "t,x,y,z\n"
            "0.5, 0.01, 0.02, -0.25\n"
            "\n"
            "1.5, 0.03, -0.02, -0.23\n"
            "2.5, -0.01, 0.00, -0.24\n");
  const Scenario s = Parse(Doc(Recorded(dir / "r.csv")), dir);
  const Reference ref(s.reference);
  const Eigen::Vector3d p0(0.01, 0.02, -0.25), p1(0.03, -0.02, -0.23), p2(-0.01, 0, -0.24);
  EXPECT_DOUBLE_EQ(ref.EndTime(), 2.5);
  for (double t : {-1.0, 0.0, 0.25, 0.5}) EXPECT_EQ(ref.At(t), p0) << t;
  for (double t : {2.5, 3.0, 100.0}) EXPECT_EQ(ref.At(t), p2) << t;
  // Exactly linear: the midpoint of rows 0 and 1 and a quarter of the way from 1 to 2 (a
  // nearest-neighbour or held-row reader gives a row there, 2 cm away).
  EXPECT_LT((ref.At(1.0) - 0.5 * (p0 + p1)).norm(), 1e-15);
  EXPECT_LT((ref.At(1.75) - (0.75 * p1 + 0.25 * p2)).norm(), 1e-15);
  EXPECT_LT((ref.At(1.5) - p1).norm(), 1e-15);
  // The duration defaults to the end time, as for the other references.
  json doc = Doc(Recorded(dir / "r.csv"));
  doc.erase("duration_s");
  EXPECT_DOUBLE_EQ(Parse(doc, dir).duration_s, 2.5);
}

struct BadFile {
  const char* what;
  const char* text;
  const char* line;    // ":<line>:" after the file's path
  const char* column;  // the column named
  const char* also;    // more of the message
};

TEST(RecordedReference, BadFilesAreRefusedNamingFileLineAndColumn) {
  const fs::path dir = TempDir("bad");
  const std::vector<BadFile> cases = {
      {"missing column", "t, x, y\n0, 1, 2\n1, 1, 2\n", ":1:", "column 'z'",
       "no such column (the header has: t, x, y)"},
      {"time not increasing", "t,x,y,z\n0,0,0,0\n1,0,0,0\n\n0.5,0,0,0\n", ":5:", "column 't'",
       "expected the time to increase, found 0.5 after 1"},
      {"repeated time", "t,x,y,z\n0,0,0,0\n0,1,0,0\n", ":3:", "column 't'", "increase"},
      {"NaN cell", "t,x,y,z\n0,0,0,0\n1,0,nan,0\n", ":3:", "column 'y'",
       "expected a finite number, found 'nan'"},
      {"non-numeric cell", "t,x,y,z\n0,0,0,0\n1,0,0,1cm\n", ":3:", "column 'z'", "'1cm'"},
      {"empty cell", "t,x,y,z\n0,,0,0\n1,0,0,0\n", ":2:", "column 'x'", "found ''"},
      {"one row", "t,x,y,z\n0,0,0,0\n", ":2:", "'t', 'x', 'y', 'z'", "expected at least two rows"},
      {"empty file", "", ":1:", "'t', 'x', 'y', 'z'", "found an empty file"},
      {"ragged row", "t,x,y,z\n0,0,0,0\n1,0,0\n", ":3:", "column 'z'",
       "expected 4 comma-separated fields as in the header, found 3"},
      {"long row", "t,x,y,z\n0,0,0,0,7\n1,0,0,0\n", ":2:", "column 'z'", "found 5"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(cases[i].what);
    const fs::path file = dir / fmt::format("bad{}.csv", i);
    WriteText(file, cases[i].text);
    try {
      Parse(Doc(Recorded(file)), dir);
      ADD_FAILURE() << "accepted";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.key(), "reference.file");
      EXPECT_THAT(e.what(), HasSubstr(file.string() + cases[i].line));
      EXPECT_THAT(e.what(), HasSubstr(cases[i].column));
      EXPECT_THAT(e.what(), HasSubstr(cases[i].also));
    }
  }
}

TEST(RecordedReference, KeysAreRequiredAndChecked) {
  const fs::path dir = TempDir("keys");
  WriteText(dir / "r.csv", "t,x,y,z\n0,0,0,0\n1,0,0,0\n");
  auto refused = [&](json reference, const std::string& key, const std::string& why) {
    SCOPED_TRACE(key);
    try {
      Parse(Doc(reference), dir);
      ADD_FAILURE() << "accepted";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.key(), key);
      EXPECT_THAT(e.what(), HasSubstr(why));
    }
  };
  json r = Recorded(dir / "r.csv");
  json no_time = r, no_columns = r, two = r, extra = r, missing = r;
  no_time.erase("time_column");
  no_columns.erase("columns");
  two["columns"] = {"x", "y"};
  extra["start_s"] = 1;
  missing["file"] = (dir / "nope.csv").string();
  refused(no_time, "reference.time_column", "missing");
  refused(no_columns, "reference.columns", "missing");
  refused(two, "reference.columns", "three column names");
  refused(extra, "reference.start_s", "unknown key");
  refused(missing, "reference.file", "not found");
  json far = Recorded(dir / "far.csv");
  WriteText(dir / "far.csv", "t,x,y,z\n0,0,0,0\n1,0,12,0\n");
  refused(far, "reference.file", "row 2: column 'y': implausible");
}

// Found next to the scenario file when not from the working directory, and recorded absolute.
TEST(RecordedReference, TheFileIsFoundLikeTheArmFileAndRecordedAbsolute) {
  const fs::path dir = TempDir("path");
  fs::create_directories(dir / "logs");
  WriteText(dir / "logs" / "r.csv", "t,x,y,z\n0,0,0,0\n1,0,0,0\n");
  const Scenario s = Parse(Doc(Recorded("logs/r.csv")), dir);
  EXPECT_EQ(s.reference.file, (dir / "logs" / "r.csv").lexically_normal().string());
  EXPECT_TRUE(fs::path(s.reference.file).is_absolute());
}

// The lab's log: its header has spaces after the commas; q is (θx, −θy), pressures in mbar.
json ReplayDoc(double duration_s) {
  return json{{"name", "replay"},
              {"arm", SourceDir() + "/config/arms/sopra_mirrored.yaml"},
              {"plant", {{"type", "cvode"}, {"step_s", 0.01}}},
              {"estimator", {{"type", "truth"}}},
              {"controller", {{"type", "quasi_static"}, {"rate_hz", 20}}},
              {"reference",
               {{"type", "recorded"},
                {"file", kLog6},
                {"time_column", "timestamp"},
                {"columns", {"x_ref", "y_ref", "z_ref"}}}},
              {"initial", {{"from_log", kLog6}}},
              {"duration_s", duration_s}};
}

TEST(InitialFromLog, TheRunStartsAtTheLogsFirstConfigurationAtRest) {
  const fs::path dir = TempDir("from_log");
  const Scenario s = Parse(ReplayDoc(0.2), dir);
  ASSERT_EQ(s.initial, InitialState::kFromLog);
  // The lab's first row, read here independently: q_0..q_3 = (θx, −θy, θx, −θy), p_0..p_5 mbar.
  const Eigen::Vector4d lab_q(0.14622114157855612, -0.12853042818137173, 0.13192252112371394,
                              -0.06978642432137594);
  const Eigen::Vector4d ours(lab_q[0], -lab_q[1], lab_q[2], -lab_q[3]);
  Eigen::VectorXd lab_p(6);
  lab_p << 126.26082481570768, 0, 89.8818475216856, 121.33156728989225, 0, 83.69074288259395;
  const TimeSeriesLog log = ReadLog(kLog6);
  ASSERT_LT((log.q.row(0).transpose() - Eigen::VectorXd(ours)).norm(), 1e-15);

  RunComponents c = DefaultComponentFactory()(s);
  const RunResult r = RunClosedLoop(s, c);
  ASSERT_FALSE(r.log.rows.empty());
  const LogRow& first = r.log.rows.front();
  ASSERT_EQ(first.q.size(), 4);
  EXPECT_LT((first.q - Eigen::VectorXd(ours)).cwiseAbs().maxCoeff(), 1e-9) << first.q.transpose();
  EXPECT_LT(first.dq.cwiseAbs().maxCoeff(), 1e-12);                          // at rest
  EXPECT_LT((c.initial_command - 100 * lab_p).cwiseAbs().maxCoeff(), 1e-9);  // mbar -> Pa
  EXPECT_LT((first.p_meas - 100 * lab_p).cwiseAbs().maxCoeff(), 1e-6);
  // The reference is the log's: its first row (0.04 s) held at t = 0.
  EXPECT_LT((first.ref - Eigen::Vector3d(0.02, 0.02, -0.25)).norm(), 1e-15);
}

TEST(InitialFromLog, ALogOfAnotherSizeOrAMissingOneIsRefused) {
  const fs::path dir = TempDir("from_log_bad");
  json doc = ReplayDoc(0.2);
  doc["arm"] =
      SourceDir() + "/config/arms/sopra_underactuated.yaml";  // 4 sections: nq = 8, the log's 4
  const Scenario s = Parse(doc, dir);
  try {
    DefaultComponentFactory()(s);
    ADD_FAILURE() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "initial.from_log");
    EXPECT_THAT(e.what(), HasSubstr(kLog6));
    EXPECT_THAT(e.what(), HasSubstr("4 entries"));
    EXPECT_THAT(e.what(), HasSubstr("nq = 8"));
  }
  doc = ReplayDoc(0.2);
  doc["initial"] = {{"from_log", (dir / "nope.csv").string()}};
  EXPECT_THROW(
      {
        try {
          Parse(doc, dir);
        } catch (const ConfigError& e) {
          EXPECT_EQ(e.key(), "initial.from_log");
          throw;
        }
      },
      ConfigError);
  doc["initial"] = {{"from_log", kLog6}, {"at", 1}};
  EXPECT_THROW(Parse(doc, dir), ConfigError);
  // A CSV that is not a log (no q columns ReadLog knows): refused naming the file.
  WriteText(dir / "r.csv", "t,x,y,z\n0,0,0,0\n1,0,0,0\n");
  doc["initial"] = {{"from_log", (dir / "r.csv").string()}};
  try {
    Parse(doc, dir);
    ADD_FAILURE() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "initial.from_log");
    EXPECT_THAT(e.what(), HasSubstr((dir / "r.csv").string()));
  }
}

// A softmpc run log (log.csv) starts a run too: the first q of a run started from the lab's log.
TEST(InitialFromLog, ASoftmpcRunLogIsALog) {
  const fs::path dir = TempDir("from_run_log");
  const Scenario s = Parse(ReplayDoc(0.2), dir);
  RunComponents c = DefaultComponentFactory()(s);
  const RunResult r = RunClosedLoop(s, c);
  WriteText(dir / "log.csv", FormatLogCsv(r.log));
  json doc = ReplayDoc(0.2);
  doc["initial"] = {{"from_log", (dir / "log.csv").string()}};
  const Scenario again = Parse(doc, dir);
  EXPECT_LT((again.initial_q_rad - r.log.rows[0].q).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((again.initial_p_pa - r.log.rows[0].p_meas).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(RecordedReference, RoundTripsThroughTheResolvedDocumentAndTheHashSeesTheFiles) {
  const fs::path dir = TempDir("round_trip");
  const Scenario s = Parse(ReplayDoc(2), dir);
  const json j = ScenarioToJson(s);
  EXPECT_EQ(j["reference"]["type"], "recorded");
  EXPECT_EQ(j["reference"]["file"], kLog6);
  EXPECT_EQ(j["initial"], json({{"from_log", kLog6}}));
  const Scenario again = ParseScenario(j, "meta.json", SourceResolver());
  EXPECT_EQ(again.reference.type, ReferenceType::kRecorded);
  EXPECT_EQ(again.reference.file, s.reference.file);
  EXPECT_EQ(again.reference.time_column, "timestamp");
  EXPECT_EQ(again.reference.columns, (std::vector<std::string>{"x_ref", "y_ref", "z_ref"}));
  ASSERT_TRUE(again.reference.table);
  EXPECT_EQ(again.reference.table->time_s, s.reference.table->time_s);
  EXPECT_EQ(again.reference.table->points_m, s.reference.table->points_m);
  EXPECT_EQ(again.initial, InitialState::kFromLog);
  EXPECT_EQ(again.initial_log, kLog6);
  EXPECT_EQ(again.initial_q_rad, s.initial_q_rad);
  EXPECT_EQ(again.initial_p_pa, s.initial_p_pa);
  EXPECT_EQ(ScenarioToJson(again), j);
  EXPECT_EQ(ScenarioHash(again), ScenarioHash(s));

  // The hash follows the files' content, not their paths.
  const std::string text = testing::Slurp(kLog6);
  WriteText(dir / "copy.csv", text);
  json doc = ReplayDoc(2);
  doc["reference"]["file"] = (dir / "copy.csv").string();
  doc["initial"]["from_log"] = (dir / "copy.csv").string();
  const std::string copy_hash = ScenarioHash(Parse(doc, dir));
  EXPECT_EQ(copy_hash, ScenarioHash(s));
  // One reference cell changed: another hash.
  std::string edited = text;
  const std::size_t at = edited.find("0.02, 0.02, -0.25");
  ASSERT_NE(at, std::string::npos);
  edited.replace(at, 17, "0.02, 0.03, -0.25");
  WriteText(dir / "edited.csv", edited);
  doc["reference"]["file"] = (dir / "edited.csv").string();
  const std::string edited_hash = ScenarioHash(Parse(doc, dir));
  EXPECT_NE(edited_hash, copy_hash);
  // The initial log's content counts too (the reference file kept).
  doc["reference"]["file"] = (dir / "copy.csv").string();
  doc["initial"]["from_log"] = (dir / "edited.csv").string();
  EXPECT_NE(ScenarioHash(Parse(doc, dir)), copy_hash);
  EXPECT_NE(ScenarioHash(Parse(doc, dir)), edited_hash);
}

// The shipped replay: the lab's run 6, its reference and its start.
TEST(RecordedReference, TheShippedReplayReadsTheLabsRun) {
  const Scenario s =
      LoadScenario(SourceDir() + "/config/scenarios/replay_mpc_6.yaml", SourceResolver());
  EXPECT_EQ(s.reference.type, ReferenceType::kRecorded);
  EXPECT_EQ(fs::path(s.reference.file).lexically_normal(), fs::path(kLog6).lexically_normal());
  EXPECT_EQ(s.initial, InitialState::kFromLog);
  EXPECT_DOUBLE_EQ(s.duration_s, 16.4);
  EXPECT_DOUBLE_EQ(s.control_rate_hz, 20);
  const Reference ref(s.reference);
  EXPECT_DOUBLE_EQ(ref.EndTime(), 16.45);
  EXPECT_EQ(ref.At(0), Eigen::Vector3d(0.02, 0.02, -0.25));
  EXPECT_EQ(ref.At(0.08), Eigen::Vector3d(0.1, 0, -0.215));
  EXPECT_LT((ref.At(0.06) - Eigen::Vector3d(0.06, 0.01, -0.2325)).norm(), 1e-12);
}

}  // namespace
}  // namespace softmpc
