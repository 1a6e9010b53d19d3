// `softmpc simulate`: the CSV schema, the final lines, schedules, and refusal of bad numbers.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

struct Result {
  int code = -1;
  std::string output;
};

Result Simulate(const std::string& args) {
  const std::string cmd =
      std::string(SOFTMPC_BINARY_DIR "/bin/softmpc simulate --arm " SOFTMPC_SOURCE_DIR
                                     "/config/arms/sopra.yaml ") +
      args + " 2>&1";
  Result r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 512> buf;
  while (fgets(buf.data(), buf.size(), pipe)) r.output += buf.data();
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::vector<std::string> Lines(const std::string& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

std::string TempFile(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("softmpc_simulate_test_" + name)).string();
}

TEST(SimulateCommand, WritesTheTimeSeriesAndPrintsFinalQAndTip) {
  const std::string out = TempFile("cvode.csv");
  const Result r = Simulate(
      "--plant cvode --pressures 30000,0,10000,0,25000,5000 --duration 0.5 --dt 0.01 --out " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("final q_rad"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("final tip_m"), std::string::npos) << r.output;
  const auto lines = Lines(out);
  ASSERT_EQ(lines.size(), 1u + 51u);  // header, t = 0 and 50 steps
  for (const char* col : {"time_s", "p_cmd0_Pa", "p_meas5_Pa", "tip_x_m", "tip_z_m", "q0_rad",
                          "dq3_radps", "q_true0_rad", "contacts", "status"}) {
    EXPECT_NE(lines[0].find(col), std::string::npos) << col;
  }
  EXPECT_EQ(lines[1].rfind("0,30000,0,10000,0,25000,5000,", 0), 0u) << lines[1];
  // The commanded pressure has not arrived before the dead time (0.04 s): p0 still 0 at 0.03 s.
  std::stringstream row(lines[4]);
  std::string field;
  std::vector<std::string> fields;
  while (std::getline(row, field, ',')) fields.push_back(field);
  EXPECT_EQ(std::stod(fields[7]), 0.0);
  std::filesystem::remove(out);
}

TEST(SimulateCommand, FollowsAPiecewiseConstantSchedule) {
  const std::string sched = TempFile("schedule.csv"), out = TempFile("sched_out.csv");
  {
    std::ofstream f(sched);
    f << "time_s,p0,p1,p2,p3,p4,p5\n0,0,0,0,0,0,0\n0.1,20000,0,0,0,0,0\n0.2,0,0,0,40000,0,0\n";
  }
  const Result r = Simulate("--plant cvode --schedule " + sched + " --duration 0.3 --out " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto lines = Lines(out);
  ASSERT_EQ(lines.size(), 32u);
  EXPECT_EQ(lines[10].find("0.09"), 0u);  // t = 0.09 still commands zeros
  EXPECT_NE(lines[10].find(",0,0,0,0,0,0,"), std::string::npos) << lines[10];
  EXPECT_NE(lines[12].find(",20000,0,0,0,0,0,"), std::string::npos) << lines[12];
  EXPECT_NE(lines[25].find(",0,0,0,40000,0,0,"), std::string::npos) << lines[25];
  std::filesystem::remove(sched);
  std::filesystem::remove(out);
}

TEST(SimulateCommand, RefusesBadNumbersWithAClearMessage) {
  struct Case {
    std::string args, message;
  };
  for (const Case& c :
       std::vector<Case>{{"--pressures 30000,0,abc,0,25000,5000", "'abc' is not a number"},
                         {"--pressures 30000,0,nan,0,25000,5000", "not finite"},
                         {"--pressures 30000,0,inf,0,25000,5000", "not finite"},
                         {"--pressures 30000,0,1e9,0,25000,5000", "outside [0, 65000]"},
                         {"--pressures=-5,0,0,0,0,0", "outside [0, 65000]"},
                         {"--pressures 1,2,3", "expected 6 chamber pressures"},
                         {"--pressures 1,2,3,4,5,6 --duration nan", "--duration"},
                         {"--pressures 1,2,3,4,5,6 --duration -1", "--duration"},
                         {"--pressures 1,2,3,4,5,6 --dt 0", "--dt"},
                         {"--plant foo --pressures 1,2,3,4,5,6", "foo"},
                         {"", "exactly one of --pressures and --schedule"},
                         {"--schedule /nonexistent.csv", "cannot open"}}) {
    const Result r = Simulate(c.args);
    EXPECT_NE(r.code, 0) << c.args;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << " -> " << r.output;
  }
}

TEST(SimulateCommand, RunsTheBulletPlant) {
  const Result r = Simulate("--plant bullet --pressures 30000,0,10000,0,25000,5000 --duration 0.2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("final q_rad (estimated from frames)"), std::string::npos) << r.output;
}

}  // namespace

namespace {

// Row k pairs the measurement at t_k with the command issued at t_k, as the closed-loop logs do:
// a schedule step at 0.2 s shows in the row at 0.2 s, and the measured pressure follows it one
// dead time (0.04 s) later. (Logging the previous step's command shifted fitted dead times by dt.)
TEST(SimulateCommand, RowsPairTheMeasurementWithTheCommandIssuedAtThatTime) {
  const std::string schedule = TempFile("rowconv_schedule.csv");
  std::ofstream(schedule) << "time_s,p0,p1,p2,p3,p4,p5\n0,0,0,0,0,0,0\n0.2,30000,0,0,0,0,0\n";
  const std::string out = TempFile("rowconv.csv");
  const Result r = Simulate("--plant cvode --schedule " + schedule + " --duration 0.4 --dt 0.01 --out " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto lines = Lines(out);
  auto field = [](const std::string& line, int k) {
    std::stringstream ss(line);
    std::string item;
    for (int i = 0; i <= k; ++i) std::getline(ss, item, ',');
    return std::stod(item);
  };
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const double t = field(lines[i], 0), cmd = field(lines[i], 1), meas = field(lines[i], 7);
    EXPECT_EQ(cmd, t < 0.2 - 1e-9 ? 0.0 : 30000.0) << lines[i];
    if (t <= 0.24 + 1e-9) {
      EXPECT_LT(meas, 1e-6) << lines[i];
    }
    if (t >= 0.26 - 1e-9) {
      EXPECT_GT(meas, 1000.0) << lines[i];
    }
  }
}

}  // namespace

namespace {

// Issue 31 item 8: the schedule's rows are counted against max_schedule_rows of
// config/limits.yaml (here a copy in the working directory allowing 10) before it is read;
// beyond it simulate is refused with the estimate and --allow-large, which runs it anyway.
TEST(SimulateCommand, AScheduleBeyondTheWorkLimitsIsRefusedBeforeItIsRead) {
  namespace fs = std::filesystem;
  const fs::path dir = TempFile("limits");
  fs::remove_all(dir);
  fs::create_directories(dir / "config");
  std::ofstream(dir / "config" / "limits.yaml") << "max_schedule_rows: 10\n";
  const std::string schedule = TempFile("long_schedule.csv");
  {
    std::ofstream o(schedule);
    o << "time_s,p0,p1,p2,p3,p4,p5\n";
    for (int k = 0; k < 20; ++k) o << 0.01 * k << ",1000,0,0,0,0,0\n";
  }
  auto run = [&](const std::string& extra) {
    return Simulate("--schedule " + schedule + " --duration 0.05 " + extra);
  };
  const std::string cd = "cd " + dir.string() + " && ";
  // Simulate() runs from the test's working directory; prefix a cd through the shell.
  const Result refused = [&] {
    const std::string cmd = cd + SOFTMPC_BINARY_DIR "/bin/softmpc simulate --arm " SOFTMPC_SOURCE_DIR
                                 "/config/arms/sopra.yaml --schedule " + schedule +
                            " --duration 0.05 2>&1";
    Result r;
    FILE* pipe = popen(cmd.c_str(), "r");
    std::array<char, 512> buf;
    while (pipe && fgets(buf.data(), buf.size(), pipe)) r.output += buf.data();
    const int status = pipe ? pclose(pipe) : -1;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
  }();
  EXPECT_EQ(refused.code, 1) << refused.output;
  EXPECT_NE(refused.output.find("simulate --schedule: the 20 rows of " + schedule +
                                " exceed the work limits (config/limits.yaml): 20 rows > "
                                "max_schedule_rows 10"),
            std::string::npos)
      << refused.output;
  EXPECT_NE(refused.output.find("Pass --allow-large"), std::string::npos) << refused.output;
  EXPECT_EQ(refused.output.find("final q_rad"), std::string::npos) << refused.output;
  // The shipped limits allow it.
  const Result ok = run("");
  EXPECT_EQ(ok.code, 0) << ok.output;
}

}  // namespace
