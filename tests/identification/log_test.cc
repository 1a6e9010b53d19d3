#include "identification/log.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fmt/core.h>

#include <fstream>

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kData = SOFTMPC_SOURCE_DIR "/data/sopra/";

fs::path WriteTemp(const std::string& name, const std::string& text) {
  fs::path p = fs::temp_directory_path() / ("softmpc_log_test_" + name);
  std::ofstream(p) << text;
  return p;
}

// Expects ReadLog to throw a LogError at (line, column) whose message contains `what`.
void ExpectLogError(const fs::path& file, int line, int column, const std::string& what) {
  try {
    ReadLog(file);
    FAIL() << "expected LogError for " << file;
  } catch (const LogError& e) {
    EXPECT_EQ(e.file(), file.string());
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.column(), column) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(what));
    EXPECT_THAT(e.what(), HasSubstr(file.string()));
  }
}

TEST(LogTest, ValveStepLogInPascal) {
  TimeSeriesLog log = ReadLog(kData + "valve_step_log.csv");
  EXPECT_EQ(log.format, LogFormat::kValveStep);
  EXPECT_EQ(log.size(), 6719);
  EXPECT_EQ(log.num_chambers(), 6);
  EXPECT_FALSE(log.has_q());
  EXPECT_TRUE(log.skipped.empty());
  EXPECT_DOUBLE_EQ(log.time[0], 0.011);
  // Line 200 of the file: "1.991, 300, 0, ..., 293, ...": 300 mbar commanded, 293 measured.
  const int k = 198;
  EXPECT_DOUBLE_EQ(log.time[k], 1.991);
  EXPECT_DOUBLE_EQ(log.p_cmd(k, 0), 30000.0);
  EXPECT_DOUBLE_EQ(log.p_meas(k, 0), 29300.0);
  EXPECT_DOUBLE_EQ(log.p_cmd(k, 1), 0.0);
}

TEST(LogTest, LabMpcLogConvertsUnitsAndThetaYSign) {
  TimeSeriesLog log = ReadLog(kData + "MPC_logger_4.csv");
  EXPECT_EQ(log.format, LogFormat::kLabMpc);
  EXPECT_EQ(log.size(), 386);
  ASSERT_EQ(log.q.cols(), 4);
  EXPECT_EQ(log.p_cmd.cols(), 6);
  EXPECT_FALSE(log.has_p_meas());
  // First row: q_0..q_3 = 0.14130033853714627, -0.12318675476239525, 0.1175197332439046,
  // -0.05674725020266235; p_0 = 107.59640154065656 mbar.
  EXPECT_DOUBLE_EQ(log.q(0, 0), 0.14130033853714627);
  EXPECT_DOUBLE_EQ(log.q(0, 1), 0.12318675476239525);
  EXPECT_DOUBLE_EQ(log.q(0, 2), 0.1175197332439046);
  EXPECT_DOUBLE_EQ(log.q(0, 3), 0.05674725020266235);
  EXPECT_NEAR(log.p_cmd(0, 0), 10759.640154065656, 1e-9);
  // Its tip columns x, y, z (m, as logged).
  ASSERT_TRUE(log.has_tip());
  ASSERT_EQ(log.tip.rows(), log.size());
  EXPECT_DOUBLE_EQ(log.tip(0, 0), 0.03563124159550046);
  EXPECT_DOUBLE_EQ(log.tip(0, 1), 0.026965122854231617);
  EXPECT_DOUBLE_EQ(log.tip(0, 2), -0.2597684829320322);
}

TEST(LogTest, RunLogIsHeaderDrivenAndRoundTrips) {
  // Columns in an unusual order, plus columns the reader does not use.
  fs::path f = WriteTemp("run.csv",
                         "tip_x_m,q1_rad,time_s,q0_rad,p_cmd0_Pa,p_meas0_Pa,p_cmd1_Pa,"
                         "p_meas1_Pa,p_cmd2_Pa,p_meas2_Pa,status,dq0_radps,dq1_radps\n"
                         "0.1,0.02,0.0,0.01,100,90,200,190,300,290,solved,1,2\n"
                         "0.1,0.03,0.1,0.02,110,95,210,195,310,295,time_limit,3,4\n");
  TimeSeriesLog log = ReadLog(f);
  EXPECT_EQ(log.format, LogFormat::kSoftmpcRun);
  ASSERT_EQ(log.size(), 2);
  EXPECT_DOUBLE_EQ(log.q(1, 0), 0.02);
  EXPECT_DOUBLE_EQ(log.q(1, 1), 0.03);
  EXPECT_DOUBLE_EQ(log.p_cmd(1, 2), 310);
  EXPECT_DOUBLE_EQ(log.p_meas(0, 1), 190);
  EXPECT_DOUBLE_EQ(log.dq(1, 1), 4);
  fs::path g = fs::temp_directory_path() / "softmpc_log_test_rt.csv";
  WriteRunLog(log, g);
  TimeSeriesLog back = ReadLog(g);
  EXPECT_EQ(back.time, log.time);
  EXPECT_EQ(back.q, log.q);
  EXPECT_EQ(back.p_cmd, log.p_cmd);
  EXPECT_EQ(back.p_meas, log.p_meas);
  EXPECT_EQ(back.dq, log.dq);
}

TEST(LogTest, NaNAndMissingRowsAreReportedAndSkipped) {
  fs::path f = WriteTemp("nan.csv",
                         "time_s,q0_rad,q1_rad,p_cmd0_Pa\n"
                         "0.0,0.1,0.2,1\n"
                         "0.1,nan,0.2,1\n"
                         "0.2,0.1,,1\n"
                         "0.3,0.3,0.4,2\n"
                         "0.4,0.5,0.6,inf\n"
                         "0.5,0.7,0.8,3\n");
  TimeSeriesLog log = ReadLog(f);
  ASSERT_EQ(log.size(), 3);
  EXPECT_EQ(log.skipped, (std::vector<int>{3, 4, 6}));
  EXPECT_DOUBLE_EQ(log.time[1], 0.3);
  EXPECT_DOUBLE_EQ(log.q(1, 0), 0.3);
  EXPECT_TRUE(log.q.allFinite());
  EXPECT_TRUE(log.p_cmd.allFinite());
  ASSERT_EQ(log.warnings.size(), 4u);
  EXPECT_THAT(log.warnings[0], HasSubstr("3 row(s)"));
  EXPECT_THAT(log.warnings[1], HasSubstr(":3: row skipped: column 2 (q0_rad) is not finite"));
  EXPECT_THAT(log.warnings[2], HasSubstr(":4: row skipped: column 3 (q1_rad) is empty"));
  // The holes split the samples into pieces no fit integrates across.
  auto pieces = log.ContiguousPieces();
  ASSERT_EQ(pieces.size(), 3u);
  EXPECT_EQ(pieces[0], std::make_pair(0, 1));
  EXPECT_EQ(pieces[1], std::make_pair(1, 2));
  EXPECT_EQ(pieces[2], std::make_pair(2, 3));
}

TEST(LogTest, MostlyNaNIsAnError) {
  fs::path f = WriteTemp("mostly_nan.csv",
                         "time_s,p_cmd0_Pa\n0,1\n0.1,nan\n0.2,nan\n0.3,nan\n0.4,2\n");
  ExpectLogError(f, 0, 0, "3 of 5 data rows have NaN or missing values");
}

TEST(LogTest, MalformedFilesNameLineColumnAndExpectation) {
  ExpectLogError(WriteTemp("fields.csv", "time_s,p_cmd0_Pa\n0,1\n0.1,2,3\n"), 3, 0,
                 "expected 2 comma-separated fields");
  ExpectLogError(WriteTemp("garbage.csv", "time_s,p_cmd0_Pa\n0,1\n0.1,abc\n"), 3, 2,
                 "(p_cmd0_Pa) expected a number, found 'abc'");
  ExpectLogError(WriteTemp("time.csv", "time_s,p_cmd0_Pa\n0,1\n0.2,2\n0.1,3\n"), 4, 1,
                 "expected time to increase, found 0.1 after 0.2");
  ExpectLogError(WriteTemp("nohdr.csv", "foo,bar\n0,1\n"), 1, 0, "expected a softmpc run log");
  ExpectLogError(WriteTemp("nop.csv", "time_s,q0_rad,q1_rad\n0,1,2\n1,2,3\n"), 1, 0,
                 "expected chamber pressure columns");
  ExpectLogError(WriteTemp("gap.csv", "time_s,p_cmd0_Pa,p_cmd2_Pa\n0,1,2\n1,2,3\n"), 1, 0,
                 "index 1 is missing");
  ExpectLogError(WriteTemp("valve.csv", "time(sec), p_meas[0]\n0,1\n1,2\n"), 1, 0,
                 "expected a column 'p_des[0]'");
  ExpectLogError(WriteTemp("empty.csv", ""), 1, 0, "empty file");
  ExpectLogError(WriteTemp("onerow.csv", "time_s,p_cmd0_Pa\n0,1\n"), 0, 0,
                 "expected at least 2 usable data rows");
  ExpectLogError("/nonexistent/softmpc.csv", 0, 0, "cannot open file");
}

}  // namespace
}  // namespace softmpc

namespace softmpc {
namespace {

// Issue 31 item 10: timestamps no logger produces are refused with the file and the line, before
// any fit divides by them (they reached Ceres and SuiteSparse, whose own lines were all the user
// saw).
TEST(LogTest, DegenerateTimestampsAreRefusedWithFileAndLine) {
  // Line 4 is 1e-10 s after line 3 in a log sampled every 0.1 s.
  ExpectLogError(WriteTemp("dup_time.csv",
                           "time_s,p_cmd0_Pa\n0,1\n0.1,2\n0.1000000001,3\n0.3,4\n0.4,5\n"),
                 4, 1, "0.1000000001 s is 1e-10 s after the previous sample (line 3): below 1e-06 s");
  // Time in nanoseconds' worth of seconds: every interval 1e-9 s.
  ExpectLogError(WriteTemp("ns_time.csv",
                           "time_s,p_cmd0_Pa\n0,1\n1e-9,2\n2e-9,3\n3e-9,4\n"),
                 3, 1, "(time_s) 1e-09 s is 1e-09 s after the previous sample (line 2)");
  // 1 ms apart in a log sampled every 10 s: garbled.
  ExpectLogError(WriteTemp("garbled.csv", "time_s,p_cmd0_Pa\n0,1\n10,2\n10.001,3\n20,4\n30,5\n"),
                 4, 1, "less than 0.001 of the log's median interval 10 s");
  // A jittery logger is data: intervals of 0.03 to 0.07 s around 0.05 s.
  const TimeSeriesLog ok = ReadLog(
      WriteTemp("jitter.csv", "time_s,p_cmd0_Pa\n0,1\n0.03,2\n0.1,3\n0.15,4\n0.2,5\n"));
  EXPECT_EQ(ok.size(), 5);
}

// A log with many skipped rows lists the first kMaxRowWarnings and counts them all (a million
// NaN rows were a million warning lines).
TEST(LogTest, SkippedRowsBeyondTheFirstAreCountedNotEachWarned) {
  std::string text = "time_s,p_cmd0_Pa\n";
  for (int k = 0; k < 100; ++k)
    text += fmt::format("{},{}\n", 0.01 * k, k % 3 == 1 ? std::string("nan") : std::string("1"));
  const TimeSeriesLog log = ReadLog(WriteTemp("many_nan.csv", text));
  EXPECT_EQ(log.skipped.size(), 33u);
  ASSERT_EQ(log.warnings.size(), 21u);  // kMaxRowWarnings + the count
  EXPECT_THAT(log.warnings[0], HasSubstr("33 row(s) with NaN or missing values skipped (the "
                                         "first 20 below)"));
}

// The reader's progress callback: every progress_rows data rows, with the rows and the line.
TEST(LogTest, ProgressIsReportedEveryProgressRows) {
  std::string text = "time_s,p_cmd0_Pa\n";
  for (int k = 0; k < 25; ++k) text += fmt::format("{},1\n", 0.01 * k);
  LogReadOptions o;
  o.progress_rows = 10;
  std::vector<std::pair<long, long>> calls;
  o.progress = [&](long rows, long line) { calls.emplace_back(rows, line); };
  (void)ReadLog(WriteTemp("progress.csv", text), o);
  EXPECT_EQ(calls, (std::vector<std::pair<long, long>>{{10, 11}, {20, 21}}));
}

}  // namespace
}  // namespace softmpc
