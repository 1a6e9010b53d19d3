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

/// Duration or memory in human units ("3.2 h", "1.5 GB").
std::string HumanSeconds(double s);
std::string HumanBytes(double b);

}  // namespace softmpc
