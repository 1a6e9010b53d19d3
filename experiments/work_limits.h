// Limits on the work of one run (config/limits.yaml): a run whose estimated samples, plant
// steps, horizon, links or sections exceed them is refused before any output unless the user
// passes --allow-large; the refusal carries an estimate of compute time and memory.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "experiments/scenario.h"

namespace softmpc {

struct WorkLimits {
  std::int64_t max_samples = 1000000;
  std::int64_t max_plant_steps = 50000000;
  int max_horizon = 100;
  int max_links_per_segment = 50;
  int max_sections = 16;
  double max_estimated_s = 86400;
  double max_estimated_bytes = 4e9;
  std::map<std::string, double> plant_step_cost_s{{"default", 5e-5}};
  std::map<std::string, double> controller_step_cost_s{{"default", 0.015}};
  double bytes_per_sample = 600;
  /// Input files (counted before they are read): the rows of all the logs one `identify`
  /// reads, and of a `simulate --schedule`.
  std::int64_t max_log_rows = 1000000;
  std::int64_t max_schedule_rows = 1000000;
  /// identify's cost per log row and per second of logged time, by --fit (and "default"), and
  /// its memory per log row.
  std::map<std::string, double> log_row_cost_s{
      {"pressure", 5e-5}, {"dynamics", 1.1e-3}, {"twin", 1e-3}, {"koopman", 3e-5},
      {"default", 1.1e-3}};
  std::map<std::string, double> log_second_cost_s{
      {"pressure", 0.0}, {"dynamics", 0.08}, {"twin", 2.0}, {"koopman", 0.0}, {"default", 2.0}};
  std::map<std::string, double> log_row_bytes{
      {"pressure", 400}, {"dynamics", 2000}, {"twin", 2000}, {"default", 2000}};
  bool allow_large = false;  ///< --allow-large: exceeding a limit only prints the estimate
};

/// Reads config/limits.yaml (schema there). Throws ConfigError naming the file and key.
WorkLimits LoadWorkLimits(const std::string& file);

struct WorkEstimate {
  std::int64_t samples = 0, plant_steps = 0;
  int horizon = 0, links_per_segment = 0, sections = 0;  ///< 0: not known / not applicable
  double seconds = 0, bytes = 0;
  std::string exceeded;          ///< "" or which limits are exceeded
  std::string Describe() const;  ///< "N samples, M plant steps, ≈ T of compute, ≈ B"
};

WorkEstimate EstimateWork(const Scenario& scenario, const WorkLimits& limits);

/// Throws std::runtime_error naming the run, the limits exceeded and the estimate unless
/// limits.allow_large; returns the estimate (exceeded set if over a limit).
WorkEstimate CheckWork(const std::string& run_id, const Scenario& scenario,
                       const WorkLimits& limits);

/// An open-loop run (simulate, excite): `samples` plant steps of the given plant type, each
/// logging about `bytes_per_sample`. Throws std::invalid_argument beyond the hard bound
/// kMaxControlSteps, or (unless limits.allow_large) beyond max_samples, with the estimate.
WorkEstimate CheckOpenLoopWork(const std::string& command, double samples,
                               const std::string& plant_type, double bytes_per_sample,
                               const WorkLimits& limits);

/// The input files of a command (identify's logs, simulate's schedule), counted before they are
/// read: `rows` rows of `what`, estimated at `seconds` and `bytes`. Over `max_rows` (named by
/// `max_key` in config/limits.yaml), max_estimated_s or max_estimated_bytes it throws
/// std::invalid_argument naming the command, the limits exceeded, the estimate and
/// --allow-large, unless limits.allow_large; returns the estimate (exceeded set if over a limit).
WorkEstimate CheckInputWork(const std::string& command, const std::string& what,
                            std::int64_t rows, std::int64_t max_rows, const char* max_key,
                            double seconds, double bytes, const WorkLimits& limits);

/// The cost of `type` in a cost table of config/limits.yaml: its entry, else "default" (0 if
/// neither).
double CostOf(const std::map<std::string, double>& costs, const std::string& type);

/// Duration or memory in human units ("3.2 h", "1.5 GB").
std::string HumanSeconds(double s);
std::string HumanBytes(double b);

}  // namespace softmpc
