// `softmpc serve`: one controller as a real-time loop on the monotonic clock, against a plant
// on the other side of the transport (docs/realtime.md).
//
// Each period T (the scenario's controller rate), at the absolute deadline t_0 + k·T:
//   1. take the newest accepted measurement (every newer one that arrived is decoded; older,
//      duplicated or malformed ones are refused and counted: wire.h Receiver)
//   2. watchdog: if the newest measurement's capture time is older than max_age (default 2 T),
//      hold the last command, sent with the hold flag (the step is logged with fallback = 1)
//      until a fresh measurement comes; since the check runs every period, the hold begins
//      within max_age + T (3 T by default) of the last fresh measurement's capture
//   3. otherwise: estimator → observation → Compute(observation, preview at t_k) → send
//   4. Prepare(preview at t_{k+1}) (real-time iteration's preparation) and sleep to t_{k+1}
// The run is logged as `softmpc run` logs one (run_log.h: time_s = k·T from the first
// deadline; tip is the plant's true tip carried in the measurement), with timing.csv beside it
// (per step: wake lateness, measurement age, compute time, measurement-to-command latency) and
// a "served" section in meta.json (counters; p50/p99/max of the wake lateness, the measurement
// age, the compute, and the latency from capture to command send; endpoints).
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "experiments/runner.h"
#include "experiments/scenario.h"
#include "realtime/rt_settings.h"
#include "realtime/transport.h"

namespace softmpc::realtime {

struct ServeOptions {
  std::string measurements_endpoint;  ///< the plant server's measurement PUB (connect)
  std::string commands_endpoint;      ///< the plant server's command SUB (connect)
  double max_age_periods = 2;         ///< a measurement older than this × T is stale
  double startup_timeout_s = 10;      ///< for the first measurement
  WireFaults faults;                  ///< injected on the commands sent
  RealtimeSettings rt;
  bool quiet = false;
  bool IsValid(std::string* why) const;
};

/// Reads config/realtime/serve.yaml's keys (max_measurement_age_periods, startup_timeout_s)
/// into `o`; throws ConfigError naming the file and key.
void ReadServeConfig(const std::string& file, ServeOptions* o);

/// Set from a signal handler: the loop ends at its next step (or wake), the log so far kept.
std::atomic<bool>& StopRequested();
/// SIGINT and SIGTERM set StopRequested() (no SA_RESTART, so sleeps and polls return).
void InstallStopHandlers();

/// The served loop as a RunLoop (experiments/runner.h): uses the components' controller and
/// estimator (the plant is the remote one; c.plant only names it in meta.json). Throws
/// std::runtime_error if no measurement arrives within the startup timeout, or the scenario
/// has faults (the served run's faults are the wire's: plant-server --fault).
RunResult ServeClosedLoop(const Scenario& scenario, RunComponents& c, const ServeOptions& o);

/// Percentile (0…100) of `values` (sorted in place), NaN when empty.
double Percentile(std::vector<double>* values, double p);

}  // namespace softmpc::realtime
