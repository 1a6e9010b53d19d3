// Serve.* and PlantServer.*: `softmpc serve` and `softmpc plant-server` as the two processes of
// a served loop on loopback ports the system chooses (docs/realtime.md). Every wait is on a
// message: a line a process prints, a number of measurements seen on the plant server's stream
// (the test subscribes to it as a second reader), or a process's exit; never a fixed sleep.
// Timings are not asserted: the watchdog properties are checked row by row from the logs,
// against the same clock reading the process acted on.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <random>
#include <set>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/components.h"
#include "experiments/metrics.h"
#include "experiments/output.h"
#include "experiments/run_log.h"
#include "experiments/runner.h"
#include "experiments/scenario.h"
#include "common/config_error.h"
#include "model/arm_model.h"
#include "realtime/plant_server.h"
#include "realtime/transport.h"
#include "realtime/wire.h"

extern char** environ;

namespace softmpc::realtime {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

const std::string kBin = std::string(SOFTMPC_BINARY_DIR) + "/bin/softmpc";
const std::string kScenario = std::string(SOFTMPC_SOURCE_DIR) + "/config/scenarios/circle.yaml";
constexpr double kT = 1.0 / 15;  // the circle's controller period (s)

// A child process: stdout to a file, stderr through a pipe the test reads.
struct Child {
  pid_t pid = -1;
  int err = -1;
  std::string seen;  // stderr read so far

  // Waits up to timeout_s for `text` on stderr (false if the child exits or time runs out).
  bool WaitFor(const std::string& text, double timeout_s = 60) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (seen.find(text) == std::string::npos) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          end - std::chrono::steady_clock::now());
      if (left.count() <= 0) return false;
      pollfd p{err, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return false;
      char buf[4096];
      const ssize_t n = ::read(err, buf, sizeof buf);
      if (n <= 0) return false;
      seen.append(buf, static_cast<std::size_t>(n));
    }
    return true;
  }
  // Sends `sig` (0: none) and waits for the exit; returns the exit status, or 128 + signal.
  int Stop(int sig = 0) {
    if (pid < 0) return -1;
    if (sig != 0) ::kill(pid, sig);
    int st = 0;
    while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
    }
    pid = -1;
    char buf[4096];
    ssize_t n;
    while ((n = ::read(err, buf, sizeof buf)) > 0) seen.append(buf, static_cast<std::size_t>(n));
    ::close(err);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
  ~Child() {
    if (pid > 0) Stop(SIGKILL);
  }
};

std::unique_ptr<Child> Spawn(const std::vector<std::string>& args, const fs::path& out_file) {
  auto c = std::make_unique<Child>();
  int fds[2];
  if (::pipe(fds) != 0) return c;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 2);
  posix_spawn_file_actions_addclose(&fa, fds[0]);
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(kBin.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  if (posix_spawn(&c->pid, kBin.c_str(), &fa, nullptr, argv.data(), environ) != 0) c->pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  ::close(fds[1]);
  c->err = fds[0];
  return c;
}

struct Dir {
  fs::path path;
  Dir() {
    char tmpl[] = "/tmp/softmpc-serve-test-XXXXXX";
    path = ::mkdtemp(tmpl);
  }
  ~Dir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// Waits for the plant server's endpoints file (written once it has bound; the process prints
// its endpoints then) and returns it.
json Endpoints(Child& plant, const fs::path& file) {
  EXPECT_TRUE(plant.WaitFor("softmpc plant-server: measurements", 60)) << plant.seen;
  return json::parse(ReadFile(file));
}

// Counts n measurements on the plant server's stream: the test's clock.
void SeeMeasurements(Subscriber& sub, int n) {
  std::vector<std::uint8_t> b;
  int seen = 0;
  for (int i = 0; i < 100 * n && seen < n; ++i)
    if (sub.Receive(&b, 100'000'000)) ++seen;
  ASSERT_EQ(seen, n) << "the plant server stopped publishing";
}

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  int col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
};

Csv ReadCsv(const fs::path& file) {
  Csv c;
  std::istringstream in(ReadFile(file));
  std::string line;
  std::getline(in, line);
  std::stringstream hs(line);
  for (std::string cell; std::getline(hs, cell, ',');) c.header.push_back(cell);
  while (std::getline(in, line)) {
    std::vector<double> r;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) r.push_back(std::strtod(cell.c_str(), nullptr));
    c.rows.push_back(r);
  }
  return c;
}

fs::path RunDir(const fs::path& out) {
  for (const auto& e : fs::directory_iterator(out / "runs"))
    if (e.is_directory() && e.path().filename().string()[0] != '.') return e.path();
  return {};
}

// Every command the controller sent and the plant applied is finite, in [0, p_max], and (the
// controller's) within the rate limit: robust_mpc's du_max_pa = 10 kPa on the pseudo-pressures
// moves a chamber by at most 1 + 0.866 times that per step (the chamber map's largest row sum).
void ExpectCommandsInLimits(const fs::path& run_dir, const fs::path& plant_dir) {
  const double p_max = 65000, dp_max = 1.87 * 10000 + 1e-6;
  if (!run_dir.empty()) {
    const RunLog log = ReadLogCsv(run_dir / "log.csv");
    for (std::size_t k = 0; k < log.rows.size(); ++k) {
      const Eigen::VectorXd& p = log.rows[k].p_cmd;
      ASSERT_TRUE(p.allFinite()) << k;
      EXPECT_GE(p.minCoeff(), -1e-9) << k;
      EXPECT_LE(p.maxCoeff(), p_max + 1e-9) << k;
      if (k > 0) {
        EXPECT_LE((p - log.rows[k - 1].p_cmd).cwiseAbs().maxCoeff(), dp_max) << k;
      }
    }
  }
  if (!plant_dir.empty()) {
    const Csv pl = ReadCsv(plant_dir / "plant_log.csv");
    const int p0 = pl.col("p_applied0_Pa"), cmd = pl.col("cmd_seq");
    double last_seq = 0;
    for (const auto& r : pl.rows) {
      for (int i = 0; i < 6; ++i) {
        EXPECT_TRUE(std::isfinite(r[p0 + i]));
        EXPECT_GE(r[p0 + i], 0.0);
        EXPECT_LE(r[p0 + i], p_max);
      }
      EXPECT_GE(r[cmd], last_seq);  // never an older command after a newer one
      last_seq = r[cmd];
    }
  }
}

// The controller's watchdog, row by row from timing.csv: a step is a hold exactly when its
// newest measurement was older than max_age = 2 periods at the time the step looked, and a
// held step repeats the previous command.
void ExpectControllerWatchdog(const fs::path& run_dir, long* stale_rows) {
  const Csv t = ReadCsv(run_dir / "timing.csv");
  const RunLog log = ReadLogCsv(run_dir / "log.csv");
  ASSERT_EQ(t.rows.size(), log.rows.size());
  const int age = t.col("meas_age_ms"), stale = t.col("stale");
  *stale_rows = 0;
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    const bool is_stale = t.rows[k][stale] != 0;
    // timing.csv rounds ages to 1e-4 ms
    if (t.rows[k][age] > 2 * kT * 1e3 + 1e-3) {
      EXPECT_TRUE(is_stale) << k;
    }
    if (t.rows[k][age] < 2 * kT * 1e3 - 1e-3) {
      EXPECT_FALSE(is_stale) << k;
    }
    if (is_stale) {
      ++*stale_rows;
      EXPECT_TRUE(log.rows[k].fallback) << k;
      if (k > 0) {
        EXPECT_EQ(log.rows[k].p_cmd, log.rows[k - 1].p_cmd) << k;
      }
    }
  }
}

// A served run and the simulated run of the same scenario on the same plant (CVODE, the
// circle, robust_mpc at 15 Hz), 10 s: the metrics skip the first second, so 9 s (135 steps,
// most of a lap) are compared. What separates the two:
// the served controller acts on a measurement up to one sensor period old (100 Hz), its
// command reaches the valves after the compute and the transport, and the sensor noise is
// drawn at other instants. The bound is that delay at the reference's speed,
// v·(measurement age p99 + latency p99) with v = 2π·0.10 m / 10 s, plus 1.5 mm for the noise
// (the plant sensor's: a different draw moves the RMSE by well under that).
TEST(Serve, AgreesWithTheSimulatedRunWithinWhatItsLatencyExplains) {
  Dir dir;
  const double duration = 10;
  auto plant = Spawn({"plant-server", kScenario, "--out", (dir.path / "plant").string(),
                      "--endpoints-file", (dir.path / "ep.json").string()},
                     dir.path / "plant.out");
  const json ep = Endpoints(*plant, dir.path / "ep.json");
  auto serve = Spawn({"serve", kScenario, "--out", (dir.path / "served").string(),
                      "--endpoints-file", (dir.path / "ep.json").string(), "--duration",
                      std::to_string(duration), "--no-plots"},
                     dir.path / "serve.out");
  ASSERT_EQ(serve->Stop(), 0) << serve->seen;
  EXPECT_EQ(plant->Stop(SIGTERM), 0) << plant->seen;  // clean shutdown, its log flushed
  const fs::path run = RunDir(dir.path / "served");
  ASSERT_FALSE(run.empty());
  const json meta = json::parse(ReadFile(run / "meta.json"));
  EXPECT_EQ(meta["plant_status"], "ok");
  EXPECT_EQ(meta["rows"], 150);
  EXPECT_EQ(meta["served"]["stale_steps"], 0);
  // the report of a served run, as of any run
  EXPECT_TRUE(fs::exists(dir.path / "served" / "summary.md"));
  ExpectCommandsInLimits(run, dir.path / "plant");

  Scenario s = LoadScenario(kScenario, [](const std::string& p) {
    return fs::exists(p) ? p : std::string(SOFTMPC_SOURCE_DIR) + "/" + p;
  }, {ScenarioOverride{"duration_s", duration, "--duration"}});
  RunComponents c = DefaultComponentFactory()(s);
  const RunResult sim = RunClosedLoop(s, c);
  const RunMetrics ms = ComputeMetrics(sim.log, MetricsOptionsFor(s, c.p_max_pa));
  const json served_metrics = json::parse(ReadFile(run / "metrics.json"));
  const double rmse_served = served_metrics["rmse_m"].get<double>();
  const double v = 2 * M_PI * 0.10 / 10;
  const double delay_s = (meta["served"]["measurement_age_ms"]["p99"].get<double>() +
                          meta["served"]["latency_ms"]["p99"].get<double>()) * 1e-3;
  const double bound = v * delay_s + 1.5e-3;
  RecordProperty("rmse_served_m", std::to_string(rmse_served));
  RecordProperty("rmse_simulated_m", std::to_string(ms.rmse_m));
  RecordProperty("bound_m", std::to_string(bound));
  std::fprintf(stderr, "served rmse %.5f m, simulated %.5f m, bound on the difference %.5f m\n",
               rmse_served, ms.rmse_m, bound);
  EXPECT_LE(std::abs(rmse_served - ms.rmse_m), bound);
}

// Any plant behind the wire: Bullet and the twin serve the circle as CVODE does (every row
// logged, every command within its limits, the watchdog holding exactly the steps whose
// measurement was too old), and the plant server says which it ran. Wall-clock scheduling on a
// loaded machine can make a few measurements stale (seen: 3 of 30 on Bullet, 19 on the twin at
// load 9), so stale steps are checked row by row against their ages, and bounded, not required 0.
TEST(PlantServer, ServesTheBulletAndTwinPlants) {
  for (const std::string type : {"bullet", "twin"}) {
    SCOPED_TRACE(type);
    Dir dir;
    auto plant = Spawn({"plant-server", kScenario, "--plant", type, "--out",
                        (dir.path / "plant").string(), "--endpoints-file",
                        (dir.path / "ep.json").string()},
                       dir.path / "plant.out");
    const json ep = Endpoints(*plant, dir.path / "ep.json");
    auto serve = Spawn({"serve", kScenario, "--plant", type, "--out",
                        (dir.path / "served").string(), "--endpoints-file",
                        (dir.path / "ep.json").string(), "--duration", "2", "--no-plots"},
                       dir.path / "serve.out");
    ASSERT_EQ(serve->Stop(), 0) << serve->seen;
    EXPECT_EQ(plant->Stop(SIGTERM), 0) << plant->seen;
    const fs::path run = RunDir(dir.path / "served");
    ASSERT_FALSE(run.empty());
    const json meta = json::parse(ReadFile(run / "meta.json"));
    EXPECT_EQ(meta["plant_status"], "ok");
    // 2 s at 15 Hz: 30 steps, the last one lost when the wall clock ends the run a little early.
    EXPECT_GE(meta["rows"].get<int>(), 29);
    EXPECT_LE(meta["rows"].get<int>(), 30);
    long stale_rows = 0;
    ExpectControllerWatchdog(run, &stale_rows);
    EXPECT_EQ(meta["served"]["stale_steps"].get<long>(), stale_rows);
    EXPECT_LE(stale_rows, 20) << "most steps had no fresh measurement: the plant was not served";
    const std::string pmeta = ReadFile(dir.path / "plant" / "plant_meta.json");
    EXPECT_NE(pmeta.find(type), std::string::npos) << pmeta;
    ExpectCommandsInLimits(run, dir.path / "plant");
  }
}

// The circle with an arm file that gives its safe pressures (3 kPa in every chamber), in `dir`.
fs::path ScenarioWithSafePressures(const fs::path& dir) {
  std::string arm = ReadFile(std::string(SOFTMPC_SOURCE_DIR) + "/config/arms/sopra.yaml");
  arm += "\nsafe_pressures_pa: 3000.0\n";
  std::ofstream(dir / "arm.yaml") << arm;
  std::string sc = ReadFile(kScenario);
  const std::string from = "arm: config/arms/sopra.yaml";
  sc.replace(sc.find(from), from.size(), "arm: " + (dir / "arm.yaml").string());
  std::ofstream(dir / "circle.yaml") << sc;
  return dir / "circle.yaml";
}

TEST(PlantServer, ArmFileSafePressuresAreReadAndChecked) {
  Dir dir;
  (void)ScenarioWithSafePressures(dir.path);
  EXPECT_EQ(ArmSafePressures((dir.path / "arm.yaml").string()), Eigen::VectorXd::Constant(6, 3000));
  EXPECT_EQ(ArmSafePressures(std::string(SOFTMPC_SOURCE_DIR) + "/config/arms/sopra.yaml").size(),
            0);
  const std::string arm = ReadFile(std::string(SOFTMPC_SOURCE_DIR) + "/config/arms/sopra.yaml");
  std::ofstream(dir.path / "bad.yaml") << arm << "\nsafe_pressures_pa: 70000\n";
  try {
    ArmSafePressures((dir.path / "bad.yaml").string());
    ADD_FAILURE() << "a safe pressure above p_max was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("safe_pressures_pa"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("p_max_pa"), std::string::npos) << e.what();
  }
  std::ofstream(dir.path / "short.yaml") << arm << "\nsafe_pressures_pa: [0, 0]\n";
  EXPECT_THROW(ArmSafePressures((dir.path / "short.yaml").string()), ConfigError);
}

// The controller is killed (SIGKILL, no goodbye): the plant server's watchdog applies the arm
// file's safe pressures once the newest command is older than command_timeout_s (0.25 s), and
// holds them.
TEST(PlantServer, AppliesTheSafePressuresWhenTheControllerIsKilled) {
  Dir dir;
  const std::string scenario = ScenarioWithSafePressures(dir.path).string();
  auto plant = Spawn({"plant-server", scenario, "--out", (dir.path / "plant").string(),
                      "--endpoints-file", (dir.path / "ep.json").string()},
                     dir.path / "plant.out");
  const json ep = Endpoints(*plant, dir.path / "ep.json");
  Subscriber sub(ep["measurements"].get<std::string>(), false);
  auto serve = Spawn({"serve", scenario, "--out", (dir.path / "served").string(),
                      "--endpoints-file", (dir.path / "ep.json").string(), "--no-plots"},
                     dir.path / "serve.out");
  ASSERT_TRUE(serve->WaitFor("running at")) << serve->seen;
  SeeMeasurements(sub, 50);  // 0.5 s of commands
  EXPECT_EQ(serve->Stop(SIGKILL), 128 + SIGKILL);
  SeeMeasurements(sub, 60);  // 0.6 s: past the timeout
  EXPECT_EQ(plant->Stop(SIGTERM), 0) << plant->seen;

  const json meta = json::parse(ReadFile(dir.path / "plant" / "plant_meta.json"));
  ASSERT_EQ(meta["watchdog_trips"].size(), 1u) << meta.dump();
  EXPECT_EQ(meta["safe_pressures_pa"], std::vector<double>(6, 3000.0));
  const double timeout = meta["command_timeout_s"].get<double>();
  EXPECT_GT(meta["watchdog_trips"][0]["after_s"].get<double>(), timeout);
  EXPECT_GT(meta["commands"]["accepted"].get<long>(), 0);
  const Csv pl = ReadCsv(dir.path / "plant" / "plant_log.csv");
  const int age = pl.col("cmd_age_s"), safe = pl.col("safe"), p0 = pl.col("p_applied0_Pa");
  long safe_rows = 0, commanded_rows = 0;
  for (const auto& r : pl.rows) {
    if (r[age] >= 0 && r[age] <= timeout - 1e-5) {
      EXPECT_EQ(r[safe], 0);
      ++commanded_rows;
    }
    if (r[age] > timeout + 1e-5) {  // the watchdog's reaction, at the instant it looked
      EXPECT_EQ(r[safe], 1);
      for (int i = 0; i < 6; ++i) EXPECT_EQ(r[p0 + i], 3000.0);  // the arm file's
      ++safe_rows;
    }
  }
  EXPECT_GT(commanded_rows, 10);
  EXPECT_GT(safe_rows, 10);
  ExpectCommandsInLimits({}, dir.path / "plant");
}

// The test list: the fuzz test extended to the transport of the real-time loop. A
// seeded stream of commands to a running plant server, most of them hostile: random bytes
// (some with the right magic, version and checksum), truncations and bit flips of valid
// commands, well-formed commands (checksum resealed) with NaN or infinite pressures or the
// wrong number of chambers, replays, and pressures far outside [0, p_max]. The server keeps
// publishing, exits cleanly, counts what it refused, and its valves only ever take a command
// that was well formed with one finite pressure per chamber (clamped to [0, p_max]).
TEST(PlantServer, FuzzedCommandsNeitherStopItNorReachTheValves) {
  Dir dir;
  auto plant = Spawn({"plant-server", kScenario, "--out", (dir.path / "plant").string(),
                      "--endpoints-file", (dir.path / "ep.json").string()},
                     dir.path / "plant.out");
  const json ep = Endpoints(*plant, dir.path / "ep.json");
  Subscriber sub(ep["measurements"].get<std::string>(), false);
  Publisher pub(ep["commands"].get<std::string>(), false);
  std::mt19937_64 rng(31);
  const std::uint32_t session = 4242;
  std::uint64_t seq = 0;
  std::set<std::uint64_t> applicable;  // well formed, 6 finite pressures: may be applied
  auto command = [&](const Eigen::VectorXd& p, std::uint64_t s) {
    WireCommand c;
    c.measurement_seq = 1;
    c.chamber_pressures = p;
    Header h;
    h.type = MessageType::kCommand;
    h.session = session;
    h.sequence = s;
    std::vector<std::uint8_t> out;
    EncodeCommand(h, c, &out);
    return out;
  };
  auto reseal = [](std::vector<std::uint8_t>* m) {
    std::memset(m->data() + 40, 0, 4);
    const std::uint32_t crc = Crc32(m->data(), m->size());
    std::memcpy(m->data() + 40, &crc, 4);
  };
  auto in_range = [&]() {
    Eigen::VectorXd p(6);
    for (int i = 0; i < 6; ++i) p[i] = static_cast<double>(rng() % 60000);
    return p;
  };
  // The subscription joins late: valid commands until the stream has been seen a while.
  for (int i = 0; i < 20; ++i) {
    pub.Send(command(in_range(), ++seq));
    applicable.insert(seq);
    SeeMeasurements(sub, 2);
  }
  const double hostile[] = {NAN, INFINITY, -INFINITY, 1e308, -1e308, -5.0, 2e5};
  std::vector<std::uint8_t> last_valid = command(in_range(), ++seq);
  applicable.insert(seq);
  for (int i = 0; i < 3000; ++i) {
    std::vector<std::uint8_t> b;
    switch (i % 7) {
      case 0: {  // noise, sometimes with a valid header's magic and version, resealed
        b.resize(rng() % 300);
        for (auto& x : b) x = static_cast<std::uint8_t>(rng());
        if (b.size() >= kHeaderBytes && (rng() & 1)) {
          std::memcpy(b.data(), "SMPC", 4);
          b[4] = 1, b[5] = 0;
          reseal(&b);
        }
        break;
      }
      case 1:  // truncated
        b = command(in_range(), ++seq);
        b.resize(rng() % b.size());
        break;
      case 2: {  // 1-3 bits flipped
        b = command(in_range(), ++seq);
        const auto clean = b;
        for (int f = 0, n = 1 + static_cast<int>(rng() % 3); f < n; ++f)
          b[rng() % b.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
        if (b == clean) applicable.insert(seq);
        break;
      }
      case 3: {  // well formed but not for this arm: a non-finite pressure or another count
        Eigen::VectorXd p = in_range();
        if (rng() & 1) {
          p[rng() % 6] = hostile[rng() % 3];  // NaN or an infinity
        } else {
          const int counts[] = {0, 1, 5, 7, 64};
          p = Eigen::VectorXd::Constant(counts[rng() % 5], 1000.0);
        }
        b = command(p, ++seq);
        break;
      }
      case 4: {  // finite but far outside [0, p_max]: applied clamped
        Eigen::VectorXd p = in_range();
        p[rng() % 6] = hostile[3 + rng() % 4];
        b = command(p, ++seq);
        applicable.insert(seq);
        break;
      }
      case 5:  // a replay of the last valid command (stale)
        b = last_valid;
        break;
      default:  // valid
        b = last_valid = command(in_range(), ++seq);
        applicable.insert(seq);
    }
    pub.Send(b);
    if (i % 100 == 99) SeeMeasurements(sub, 1);
  }
  SeeMeasurements(sub, 10);
  EXPECT_EQ(plant->Stop(SIGTERM), 0) << plant->seen;
  const json meta = json::parse(ReadFile(dir.path / "plant" / "plant_meta.json"));
  const json& c = meta["commands"];
  EXPECT_GT(c["accepted"].get<long>(), 0) << meta.dump();
  EXPECT_GT(c["bad_checksum"].get<long>(), 0) << meta.dump();
  EXPECT_GT(c["too_short"].get<long>() + c["bad_length"].get<long>(), 0) << meta.dump();
  EXPECT_GT(c["stale"].get<long>(), 0) << meta.dump();
  const Csv pl = ReadCsv(dir.path / "plant" / "plant_log.csv");
  ASSERT_GT(pl.rows.size(), 20u);
  const int cmd = pl.col("cmd_seq");
  for (const auto& r : pl.rows) {
    const auto s = static_cast<std::uint64_t>(r[cmd]);
    EXPECT_TRUE(s == 0 || applicable.count(s)) << "applied command " << s;
  }
  ExpectCommandsInLimits({}, dir.path / "plant");
}

// The plant server is killed: measurements stop; the controller holds its last command from
// the first step whose newest measurement is older than 2 periods, to the end of the run.
TEST(Serve, HoldsItsLastCommandWhenThePlantServerIsKilled) {
  Dir dir;
  auto plant = Spawn({"plant-server", kScenario, "--out", (dir.path / "plant").string(),
                      "--endpoints-file", (dir.path / "ep.json").string()},
                     dir.path / "plant.out");
  const json ep = Endpoints(*plant, dir.path / "ep.json");
  Subscriber sub(ep["measurements"].get<std::string>(), false);
  auto serve = Spawn({"serve", kScenario, "--out", (dir.path / "served").string(),
                      "--endpoints-file", (dir.path / "ep.json").string(), "--duration", "2.5",
                      "--no-plots"},
                     dir.path / "serve.out");
  ASSERT_TRUE(serve->WaitFor("running at")) << serve->seen;
  SeeMeasurements(sub, 50);
  EXPECT_EQ(plant->Stop(SIGKILL), 128 + SIGKILL);
  EXPECT_EQ(serve->Stop(), 0) << serve->seen;  // it runs to its end, holding

  const fs::path run = RunDir(dir.path / "served");
  long stale = 0;
  ExpectControllerWatchdog(run, &stale);
  const json meta = json::parse(ReadFile(run / "meta.json"));
  EXPECT_EQ(meta["served"]["watchdog_trips"], 1);
  EXPECT_EQ(meta["served"]["stale_steps"], stale);
  EXPECT_GT(stale, 5);
  // Once stale, stale to the end (nothing came back).
  const Csv t = ReadCsv(run / "timing.csv");
  bool was = false;
  for (const auto& r : t.rows) {
    if (was) {
      EXPECT_EQ(r[t.col("stale")], 1);
    }
    was = was || r[t.col("stale")] != 0;
  }
  ExpectCommandsInLimits(run, {});
}

// Measurements freeze (the plant server re-sends its last measurement from 1 s on): the copies
// are refused as stale (the same sequence number), and the controller holds.
TEST(Serve, HoldsWhenMeasurementsFreezeAndRefusesTheRepeats) {
  Dir dir;
  auto plant = Spawn({"plant-server", kScenario, "--out", (dir.path / "plant").string(),
                      "--endpoints-file", (dir.path / "ep.json").string(), "--freeze-after",
                      "1.0"},
                     dir.path / "plant.out");
  const json ep = Endpoints(*plant, dir.path / "ep.json");
  auto serve = Spawn({"serve", kScenario, "--out", (dir.path / "served").string(),
                      "--endpoints-file", (dir.path / "ep.json").string(), "--duration", "2",
                      "--no-plots"},
                     dir.path / "serve.out");
  EXPECT_EQ(serve->Stop(), 0) << serve->seen;
  EXPECT_EQ(plant->Stop(SIGTERM), 0) << plant->seen;
  const fs::path run = RunDir(dir.path / "served");
  long stale = 0;
  ExpectControllerWatchdog(run, &stale);
  EXPECT_GT(stale, 5);
  const json meta = json::parse(ReadFile(run / "meta.json"));
  EXPECT_GT(meta["served"]["measurements"]["stale"].get<long>(), 50);  // the frozen repeats
  EXPECT_GE(meta["served"]["watchdog_trips"].get<long>(), 1);
  // The controller kept sending (held) commands, so the plant server's watchdog stayed quiet.
  const json pmeta = json::parse(ReadFile(dir.path / "plant" / "plant_meta.json"));
  EXPECT_GT(pmeta["commands"]["hold_flags"].get<long>(), 0);
  ExpectCommandsInLimits(run, dir.path / "plant");
}

// Faults over the wire, both directions at once: 10 % of the messages dropped, 20 %
// duplicated, 5 % with a bit flipped. Both sides count them (the duplicates that arrived as
// stale, the flips as bad checksums), apply none twice or out of order, and keep every command
// inside its limits; the loop goes on (a lost measurement leaves a newer one a period later).
TEST(Serve, CountsDroppedDuplicatedAndCorruptedMessagesAndAppliesNoneTwice) {
  Dir dir;
  const std::vector<std::string> faults = {"--drop", "0.1", "--duplicate", "0.2", "--corrupt",
                                           "0.05"};
  std::vector<std::string> pa = {"plant-server", kScenario, "--out", (dir.path / "plant").string(),
                                 "--endpoints-file", (dir.path / "ep.json").string()};
  pa.insert(pa.end(), faults.begin(), faults.end());
  auto plant = Spawn(pa, dir.path / "plant.out");
  const json ep = Endpoints(*plant, dir.path / "ep.json");
  std::vector<std::string> sa = {"serve", kScenario, "--out", (dir.path / "served").string(),
                                 "--endpoints-file", (dir.path / "ep.json").string(),
                                 "--duration", "2", "--no-plots"};
  sa.insert(sa.end(), faults.begin(), faults.end());
  auto serve = Spawn(sa, dir.path / "serve.out");
  ASSERT_EQ(serve->Stop(), 0) << serve->seen;
  EXPECT_EQ(plant->Stop(SIGTERM), 0) << plant->seen;
  const fs::path run = RunDir(dir.path / "served");
  const json meta = json::parse(ReadFile(run / "meta.json"));
  const json pmeta = json::parse(ReadFile(dir.path / "plant" / "plant_meta.json"));
  const json& m = meta["served"]["measurements"];
  const json& sent_m = pmeta["measurements_sent"];
  EXPECT_GT(sent_m["dropped"].get<long>(), 0);
  EXPECT_GT(m["stale"].get<long>(), 0);
  EXPECT_LE(m["stale"].get<long>(), sent_m["duplicated"].get<long>());
  EXPECT_GT(m["bad_checksum"].get<long>() + m["bad_length"].get<long>() +
                m["bad_magic"].get<long>() + m["bad_version"].get<long>() +
                m["bad_type"].get<long>(),
            0);
  EXPECT_GT(m["gaps"].get<long>(), 0);
  const json& c = pmeta["commands"];
  const json& sent_c = meta["served"]["commands_sent"];
  EXPECT_LE(c["stale"].get<long>(), sent_c["duplicated"].get<long>());
  EXPECT_LE(c["accepted"].get<long>(), 30);  // one per control step at most
  EXPECT_EQ(meta["rows"], 30);
  long stale = 0;
  ExpectControllerWatchdog(run, &stale);
  ExpectCommandsInLimits(run, dir.path / "plant");
}

// Every measurement delayed by 0.2 s, more than the controller's 2-period age limit (0.133 s):
// each arrives stale, the controller holds its first command for the whole run and says so
// with the hold flag; nothing else moves the valves.
TEST(Serve, HoldsWhenEveryMeasurementIsDelayedBeyondItsAge) {
  Dir dir;
  auto plant = Spawn({"plant-server", kScenario, "--out", (dir.path / "plant").string(),
                      "--endpoints-file", (dir.path / "ep.json").string(), "--delay", "0.2"},
                     dir.path / "plant.out");
  const json ep = Endpoints(*plant, dir.path / "ep.json");
  auto serve = Spawn({"serve", kScenario, "--out", (dir.path / "served").string(),
                      "--endpoints-file", (dir.path / "ep.json").string(), "--duration", "1.5",
                      "--no-plots"},
                     dir.path / "serve.out");
  ASSERT_EQ(serve->Stop(), 0) << serve->seen;
  EXPECT_EQ(plant->Stop(SIGTERM), 0) << plant->seen;
  const fs::path run = RunDir(dir.path / "served");
  long stale = 0;
  ExpectControllerWatchdog(run, &stale);
  const RunLog log = ReadLogCsv(run / "log.csv");
  // The first step computes from the (old) first measurement only if it is young enough; from
  // then on every step holds.
  EXPECT_GE(stale, static_cast<long>(log.rows.size()) - 1);
  const json pmeta = json::parse(ReadFile(dir.path / "plant" / "plant_meta.json"));
  EXPECT_GE(pmeta["commands"]["hold_flags"].get<long>(), stale - 1);
  ExpectCommandsInLimits(run, dir.path / "plant");
}

// SIGINT ends the served run at its next step: the log so far is written (as a run that
// stopped early, exit status 3) and the plant server, sent SIGTERM, frees its ports.
TEST(Serve, StopsCleanlyOnSigintAndThePortsAreFreed) {
  Dir dir;
  auto plant = Spawn({"plant-server", kScenario, "--out", (dir.path / "plant").string(),
                      "--endpoints-file", (dir.path / "ep.json").string()},
                     dir.path / "plant.out");
  const json ep = Endpoints(*plant, dir.path / "ep.json");
  Subscriber sub(ep["measurements"].get<std::string>(), false);
  auto serve = Spawn({"serve", kScenario, "--out", (dir.path / "served").string(),
                      "--endpoints-file", (dir.path / "ep.json").string(), "--no-plots"},
                     dir.path / "serve.out");
  ASSERT_TRUE(serve->WaitFor("running at")) << serve->seen;
  SeeMeasurements(sub, 30);
  EXPECT_EQ(serve->Stop(SIGINT), 3) << serve->seen;
  EXPECT_EQ(plant->Stop(SIGTERM), 0) << plant->seen;
  const fs::path run = RunDir(dir.path / "served");
  ASSERT_FALSE(run.empty());
  const json meta = json::parse(ReadFile(run / "meta.json"));
  EXPECT_EQ(meta["plant_status"], "interrupted by a signal");
  EXPECT_GT(meta["rows"].get<int>(), 0);
  EXPECT_EQ(ReadLogCsv(run / "log.csv").rows.size(), meta["rows"].get<std::size_t>());
  EXPECT_TRUE(fs::exists(dir.path / "plant" / "plant_log.csv"));
  EXPECT_EQ(json::parse(ReadFile(dir.path / "plant" / "plant_meta.json"))["stopped_by"], "signal");
  // Both ports can be bound again at once.
  EXPECT_NO_THROW(Publisher(ep["measurements"].get<std::string>(), true));
  EXPECT_NO_THROW(Subscriber(ep["commands"].get<std::string>(), true));
}

}  // namespace
}  // namespace softmpc::realtime
