// The closed loop of one run: plant → measurement → estimator → observation → controller →
// command → plant, with sample and hold.
//
// Timeline of control step k (period T = 1 / rate, t_k = k·T, k = 0 … K−1, K = round(duration/T)):
//   1. m = plant.Measure() at t_k; observation = estimator.Update(m)
//   2. preview r(t_k + j·T), j = 0 … N (N = controller.preview_steps(), the horizon of an MPC)
//   3. command = controller.Compute(observation, preview); the compute delay d is
//        none      d = 0: the command acts from t_k (deterministic)
//        fixed     d = delay.fixed_s
//        measured  d = the controller's reported solve time (ControllerStats::solve_time_s)
//      if d ≥ T the step is a deadline miss: the command is dropped and the previous one held
//      for the whole period; otherwise the previous command acts on [t_k, t_k + d) and the
//      new one on [t_k + d, t_{k+1})
//   4. the plant integrates [t_k, t_{k+1}) in equal steps of at most plant_step_s, split at
//      t_k + d
//   5. one log row (run_log.h)
// Faults of the scenario (faults.h) act between the plant and the estimator (sensed frames and
// pressures, a held estimate) and between the held command and the plant (stuck or leaking
// valves); the log's tip is the true one.
// A non-finite command or one of the wrong size is never sent: the previous command is held
// and the row counts as a limit violation. A plant integrator failure ends the run early.
#pragma once

#include <functional>
#include <memory>
#include <utility>
#include <vector>
#include <string>

#include "controllers/controller.h"
#include "experiments/loop_monitor.h"
#include "experiments/reference.h"
#include "experiments/run_log.h"
#include "experiments/scenario.h"
#include "plants/plant.h"

namespace softmpc {

/// Turns a plant measurement (mocap frames, pressures) into the controller's observation.
class Estimator {
 public:
  virtual ~Estimator() = default;
  virtual void Reset(const Measurement& first) = 0;
  virtual const Observation& Update(const Measurement& m) = 0;
  virtual std::string name() const = 0;
};

/// Observation = the plant's ground truth q, q̇ (Measurement::q_true, dq_true).
class TruthEstimator final : public Estimator {
 public:
  void Reset(const Measurement& first) override { Update(first); }
  const Observation& Update(const Measurement& m) override;
  std::string name() const override { return "truth"; }

 private:
  Observation obs_;
};

/// Everything one run needs, built from its scenario.
struct RunComponents {
  std::unique_ptr<Plant> plant;
  std::unique_ptr<Controller> controller;
  std::unique_ptr<Estimator> estimator;
  PlantState initial;               ///< the plant's state at t = 0
  Eigen::VectorXd initial_command;  ///< chamber pressures held before the first command (Pa)
  double p_max_pa = 0;              ///< chamber pressure limit (for limit violations)
  /// The loop's checks (loop_monitor.h); null runs without them (test doubles).
  std::unique_ptr<LoopMonitor> monitor;
  nlohmann::json versions = nlohmann::json::object();  ///< component versions for metadata
};

/// Builds the components of a run; throws ConfigError on bad options.
using ComponentFactory = std::function<RunComponents(const Scenario&)>;

struct RunResult {
  RunLog log;
  std::string plant_status = "ok";  ///< "ok" or the failure that ended the run early
  double end_time_s = 0;            ///< the time the run reached (the plant's, on a failure)
  long fallback_count = 0;
  std::vector<long> fault_active_steps;  ///< per scenario fault: control steps it was active
  /// Per control step: the LoopMonitor's detection bits and the chambers of a pressure residual
  /// (empty without a monitor).
  std::vector<std::uint32_t> detections;
  std::vector<std::uint64_t> detection_chambers;
  /// Merged into the run's meta.json (a served run's wall-clock timings and wire counters).
  nlohmann::json extra_meta = nlohmann::json::object();
  /// More files of the run directory (name → content), e.g. a served run's timing.csv.
  std::vector<std::pair<std::string, std::string>> extra_files;
};

RunResult RunClosedLoop(const Scenario& scenario, RunComponents& components);

/// What runs one run's loop: RunClosedLoop by default; `softmpc serve` runs it on the wall
/// clock over a transport (realtime/served_controller.h) and writes the same run directory.
using RunLoop = std::function<RunResult(const Scenario& scenario, RunComponents& components)>;

}  // namespace softmpc
