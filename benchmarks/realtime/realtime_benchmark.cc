// The served loop on the loopback (docs/realtime.md "Measured"): `softmpc plant-server` and
// `softmpc serve` as two processes, the paper circle (config/scenarios/circle.yaml: robust_mpc,
// CVODE) at 15, 50 and 100 Hz (horizons 7, 25, 50: a 0.5 s preview; and 100 Hz with N = 25), and the simulated run of the same scenario for comparison.
// Counters, from the served run's meta.json: the loop's wake lateness after each deadline
// (period jitter, ms: p50/p99/max), measurement-to-command latency (capture to send, transport
// included, ms: p50/p99/max), compute (ms, p99), deadlines missed, stale steps, and the
// tracking RMSE of the served and the simulated run (mm).
//
//   realtime_benchmark                        3 s per rate (SOFTMPC_BENCH_SERVE_S=60: the
//                                             issue's 60 s runs)
//   SOFTMPC_BENCH_LOAD=1 realtime_benchmark   with a busy process on the other core
// BM_LoopbackTransport: the transport alone, one measurement-sized message (2 segments) from a
// PUB to a SUB blocked in its receive over tcp://127.0.0.1 (µs: p50/p99/max of send to receipt,
// encode and decode included).
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "experiments/components.h"
#include "experiments/metrics.h"
#include "experiments/output.h"
#include "experiments/runner.h"
#include "experiments/scenario.h"
#include "realtime/transport.h"
#include "realtime/wire.h"

extern char** environ;

namespace softmpc {
namespace {

namespace fs = std::filesystem;
const std::string kBin = std::string(SOFTMPC_BINARY_DIR) + "/bin/softmpc";
const std::string kScenario = std::string(SOFTMPC_SOURCE_DIR) + "/config/scenarios/circle.yaml";

double Seconds() {
  const char* env = std::getenv("SOFTMPC_BENCH_SERVE_S");
  return env ? std::max(1.0, std::atof(env)) : 3.0;
}

pid_t Spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv{const_cast<char*>(kBin.c_str())};
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  if (posix_spawn(&pid, kBin.c_str(), &fa, nullptr, argv.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

int Wait(pid_t pid) {
  int st = 0;
  while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

void BM_ServedCircle(benchmark::State& state) {
  const int rate = static_cast<int>(state.range(0));
  const double duration = Seconds();
  char tmpl[] = "/tmp/softmpc-realtime-bench-XXXXXX";
  const fs::path dir = mkdtemp(tmpl);
  // A preview of about 0.5 s at every rate, as config/suites/sweep_rate.yaml (N = 7 at 15 Hz).
  const int horizon = static_cast<int>(state.range(1));
  const std::string rate_set = "controller.rate_hz=" + std::to_string(rate);
  const std::string horizon_set = "controller.options.horizon=" + std::to_string(horizon);
  pid_t load = -1;
  if (std::getenv("SOFTMPC_BENCH_LOAD")) {
    load = fork();
    if (load == 0) {
      for (;;) {
      }
    }
  }
  nlohmann::json meta, metrics;
  for (auto _ : state) {
    const pid_t plant = Spawn({"plant-server", kScenario, "--out", (dir / "plant").string(),
                               "--endpoints-file", (dir / "ep.json").string(), "-q", "--set",
                               rate_set, "--set", horizon_set});
    const pid_t serve = Spawn({"serve", kScenario, "--out", (dir / "served").string(),
                               "--endpoints-file", (dir / "ep.json").string(), "--duration",
                               std::to_string(duration), "--no-plots", "-q", "--force", "--set",
                               rate_set, "--set", horizon_set});
    const int rc = Wait(serve);
    kill(plant, SIGTERM);
    Wait(plant);
    if (rc != 0) {
      state.SkipWithError("softmpc serve failed");
      break;
    }
    for (const auto& e : fs::directory_iterator(dir / "served" / "runs")) {
      if (e.path().filename().string()[0] == '.') continue;
      meta = nlohmann::json::parse(ReadFile(e.path() / "meta.json"));
      metrics = nlohmann::json::parse(ReadFile(e.path() / "metrics.json"));
    }
    fs::remove(dir / "ep.json");
  }
  if (load > 0) {
    kill(load, SIGKILL);
    Wait(load);
  }
  if (meta.is_null()) return;
  const nlohmann::json& s = meta["served"];
  auto get = [&](const char* what, const char* q) {
    return s[what].is_null() ? NAN : s[what][q].get<double>();
  };
  state.counters["jitter_p50_ms"] = get("wake_late_ms", "p50");
  state.counters["jitter_p99_ms"] = get("wake_late_ms", "p99");
  state.counters["jitter_max_ms"] = get("wake_late_ms", "max");
  state.counters["latency_p50_ms"] = get("latency_ms", "p50");
  state.counters["latency_p99_ms"] = get("latency_ms", "p99");
  state.counters["latency_max_ms"] = get("latency_ms", "max");
  state.counters["compute_p99_ms"] = get("compute_ms", "p99");
  state.counters["misses"] = s["deadline_misses"].get<double>();
  state.counters["steps"] = s["steps"].get<double>();
  state.counters["stale"] = s["stale_steps"].get<double>();
  state.counters["rmse_served_mm"] = metrics["rmse_m"].get<double>() * 1e3;

  // The simulated run of the same scenario.
  Scenario sc = LoadScenario(kScenario, [](const std::string& p) {
    return fs::exists(p) ? p : std::string(SOFTMPC_SOURCE_DIR) + "/" + p;
  }, {ScenarioOverride{"duration_s", duration, "--duration"},
      ScenarioOverride{"controller.rate_hz", rate, "--set " + rate_set},
      ScenarioOverride{"controller.options.horizon", horizon, "--set " + horizon_set}});
  RunComponents c = DefaultComponentFactory()(sc);
  const RunResult sim = RunClosedLoop(sc, c);
  state.counters["rmse_simulated_mm"] =
      ComputeMetrics(sim.log, MetricsOptionsFor(sc, c.p_max_pa)).rmse_m * 1e3;
  std::error_code ec;
  fs::remove_all(dir, ec);
}
BENCHMARK(BM_ServedCircle)->Args({15, 7})->Args({50, 25})->Args({100, 50})->Args({100, 25})->Iterations(1)->Unit(benchmark::kSecond);

void BM_LoopbackTransport(benchmark::State& state) {
  using namespace realtime;
  Publisher pub("tcp://127.0.0.1:*", true);
  Subscriber sub(pub.endpoint(), false);
  WireMeasurement w;
  w.m.frames.assign(3, Eigen::Isometry3d::Identity());
  w.m.chamber_pressures = Eigen::VectorXd::Constant(6, 20000);
  w.m.q_true = Eigen::VectorXd::Zero(4);
  w.m.dq_true = Eigen::VectorXd::Zero(4);
  Header h;
  h.session = 1;
  std::vector<std::uint8_t> out, in;
  WireMeasurement back;
  Receiver rx(MessageType::kMeasurement);
  // Until the subscription is through.
  for (int i = 0; i < 1000; ++i) {
    h.sequence += 1;
    EncodeMeasurement(h, w, &out);
    pub.Send(out);
    if (sub.Receive(&in, 10'000'000)) break;
  }
  std::vector<double> us;
  us.reserve(100000);
  for (auto _ : state) {
    const std::int64_t t0 = MonotonicNs();
    h.sequence += 1;
    h.send_ns = t0;
    EncodeMeasurement(h, w, &out);
    pub.Send(out);
    Header got;
    while (!(sub.Receive(&in, 100'000'000) &&
             rx.Accept(in.data(), in.size(), &got, &back) == DecodeStatus::kOk &&
             got.sequence == h.sequence)) {
    }
    us.push_back(static_cast<double>(MonotonicNs() - t0) * 1e-3);
  }
  std::sort(us.begin(), us.end());
  if (us.empty()) return;
  state.counters["p50_us"] = us[us.size() / 2];
  state.counters["p99_us"] = us[static_cast<std::size_t>(0.99 * (us.size() - 1))];
  state.counters["max_us"] = us.back();
}
BENCHMARK(BM_LoopbackTransport)->Iterations(5000)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace softmpc
