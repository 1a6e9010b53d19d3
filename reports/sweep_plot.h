// Reports of a swept suite (experiments/scenario.h: `sweep`): a metric against the swept value,
// one curve per controller, per scenario and plant, the seeds averaged.
//
// sweep.csv columns (one row per sweep value × scenario × plant × controller, sorted by those):
//   sweep, value, scenario, plant, controller, seeds, rmse_m, max_err_m, solve_ms_p99,
//   deadline_misses, fallbacks
// (means over the seeds; deadline_misses and fallbacks are sums).
// Plots: plots/sweep_<scenario>__<plant>_{rmse,solve}.{png,svg} with the .dat/.gp behind them:
// the tracking RMSE (mm) and the p99 solve time (ms) against the swept value.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "reports/report.h"

namespace softmpc {

struct SweepPoint {
  std::string sweep, scenario, plant, controller;
  int colour_index = 0;  ///< the controller's first appearance among all runs (ControllerColour)
  double value = 0;
  int seeds = 0;
  double rmse_m = 0, max_err_m = 0, solve_ms_p99 = 0;
  long deadline_misses = 0, fallbacks = 0;
};

/// The swept runs (scenario.sweep_name not empty) as seed means, sorted by sweep, scenario,
/// plant, controller (first appearance in the runs) and value. Empty: no swept run.
std::vector<SweepPoint> SweepPoints(const std::vector<RunRecord>& runs);
std::string FormatSweepCsv(const std::vector<SweepPoint>& points);

/// The axis label of a swept key: its words, and its unit from an SI suffix ("rate_hz" ->
/// "rate (Hz)", "controller.options.horizon" -> "controller options horizon").
std::string SweepAxisLabel(const std::string& key);

/// Writes the plots above (nothing when points is empty). False (with why) if gnuplot could not
/// be run; the data and scripts are written anyway.
bool WriteSweepPlots(const std::vector<SweepPoint>& points, const std::filesystem::path& plot_dir,
                     const PlotOptions& options, std::string* why);

}  // namespace softmpc
