// The free-run check: a real log's commanded pressures replayed open loop on a plant, window by
// window, each window started from the log's (smoothed) state, and the simulated q scored against
// the logged q, as the identification scores its predictions (identification/simulation.h,
// MultiStepPredictionError: the same windows, start states and scored samples), so that the
// cvode plant on the identified arm reproduces the identification's numbers and the twin's
// spread over seeds can be set beside the real trajectory.
//
// A window of horizon H starts at a log sample t0 (the first of every contiguous piece, then
// every stride after the previous start), from q, q̇ of the smoothed log at t0, the chamber
// pressures its commands give through the plant arm's valves (ActualChamberPressures), and the
// command of the row before t0 still in the valves' delay lines (Plant::MovingState). Row k's
// command is held over [t_k, t_k+1) (the log convention), the plant stepped at most max_step_s
// at a time. The simulated q at each later sample within H is compared with the logged q; for a
// twin, the measured q (its latency, noise and dropouts), for other plants the true q.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "identification/log.h"
#include "identification/smoothing.h"
#include "model/arm_model.h"
#include "plants/plant.h"

namespace softmpc {

struct FreeRunOptions {
  std::vector<double> horizons_s = {0.5, 2.0, 5.0};
  /// Windows of horizon H start every max(min_stride_s, stride_fraction · H).
  double min_stride_s = 0.25;
  double stride_fraction = 0.5;
  double max_gap_s = 0.2;    ///< no window spans a longer sample interval
  double max_step_s = 0.01;  ///< plant step
  SmoothingOptions smoothing;
  bool IsValid(std::string* why) const;
};

/// A plant to replay on: a name for the tables, and a factory called with a seed (a plant
/// without random parts ignores it; `seeds` of them are run for a stochastic one).
struct FreeRunPlant {
  std::string name;
  std::function<std::unique_ptr<Plant>(std::uint64_t seed)> make;
  bool stochastic = false;
};

/// One log × plant × horizon × seed.
struct FreeRunError {
  std::string log, plant;
  double horizon_s = 0;
  std::uint64_t seed = 0;
  double rmse_rad = 0;  ///< over every scored sample and coordinate
  Eigen::VectorXd rmse_per_coordinate_rad;
  int windows = 0, samples = 0, diverged = 0;
};

/// One log × stochastic plant × horizon: how often the real q lies inside the seeds' spread.
struct FreeRunSpread {
  std::string log, plant;
  double horizon_s = 0;
  int seeds = 0;
  double inside_fraction = 0;  ///< of scored (sample, coordinate) pairs within [min, max] of seeds
  int scored = 0;
};

struct FreeRunResult {
  std::vector<FreeRunError> errors;
  std::vector<FreeRunSpread> spreads;
};

/// Replays every log on every plant (stochastic ones once per seed 1..seeds). `progress`, if set,
/// is called after each log × plant × seed with a line to show. Throws std::invalid_argument on
/// invalid options or a log without q or commands, or whose sizes differ from the plant's.
FreeRunResult RunFreeRun(const std::vector<TimeSeriesLog>& logs,
                         const std::vector<FreeRunPlant>& plants, int seeds,
                         const FreeRunOptions& options,
                         const std::function<void(const std::string&)>& progress = {});

/// Markdown: per log and horizon, one column per plant (stochastic: median [min, max] over
/// seeds, and the fraction of the real q inside the spread), RMSE in rad.
std::string FormatFreeRun(const FreeRunResult& result);
/// CSV: one row per error (log, plant, horizon_s, seed, rmse_rad, rmse_q<i>_rad…, windows,
/// samples, diverged), then the spreads as rows with plant "<plant>:spread" and
/// inside_fraction in the rmse column's place (column `inside_fraction`).
std::string FreeRunCsv(const FreeRunResult& result);

}  // namespace softmpc
