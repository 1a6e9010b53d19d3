// Reports from run directories (experiments/suite_runner.h layout): summary.csv with one row
// per run, summary.md with the controllers side by side, and plots (PNG and SVG, by gnuplot as
// a subprocess): the tip's xy path against the reference with the obstacles drawn, and the
// tracking error over time. Metrics are recomputed from each run's log.csv and meta.json.
//
// summary.csv columns (one row per run, in suite order):
//   scenario, controller, plant, seed, run, samples, rmse_m, max_err_m, rmse_plane_m,
//   max_err_plane_m, mean_lag_s, solve_ms_p50, solve_ms_p99, solve_ms_max, limit_violations,
//   deadline_misses, fallbacks, min_clearance_m, obstacle_hits, contacts, corner_overshoot_m,
//   path_ratio, plant_status, plant_failures, capped_solves, overruns, detections,
//   false_detections
// (plant_failures: 1 if the plant failed or the run ended early; capped_solves: solves that hit
// an iteration or time cap; overruns: solves longer than the control period — metrics.h;
// detections: steps the loop's checks flagged, false_detections: those no injected fault
// explains — experiments/loop_monitor.h; -1 for a run that recorded no checks.)
// A log metrics cannot be computed from (no rows, non-finite time/reference/tip/solve time,
// time not increasing) is refused with the file, line and column (CheckLogForMetrics).
// Undefined values (no obstacles: clearance; not a square: corner overshoot) are written "nan".
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "experiments/metrics.h"
#include "experiments/run_log.h"
#include "experiments/scenario.h"

namespace softmpc {

struct RunRecord {
  std::string id;
  int index = 0;
  Scenario scenario;
  double p_max_pa = 0;
  std::string plant_status;
  std::string solver;        ///< meta.json "solver": the controller's back-end ("" if not recorded)
  std::string plant_problem;  ///< "" or why the run is incomplete (PlantProblem)
  /// Injected faults (meta.json "faults"), scenario order: type, control steps active, and
  /// steps the loop's checks detected it (-1: the run recorded no detections).
  struct Fault {
    std::string type;
    long active_steps = 0;
    long detected_steps = -1;
  };
  std::vector<Fault> faults;
  /// meta.json "detections": steps with any detection, and those no injected fault explains
  /// (-1 each: the run recorded no checks).
  long detections = -1;
  long false_detections = -1;
  RunLog log;
  RunMetrics metrics;
};

/// Every finished run under dir/runs (or dir itself if it is one run directory), in suite
/// order (meta.json index, then id). Throws std::runtime_error naming a malformed file.
std::vector<RunRecord> LoadRuns(const std::filesystem::path& dir);

std::string FormatSummaryCsv(const std::vector<RunRecord>& runs);
/// Per scenario and plant: one column per controller (means over seeds), one row per metric.
std::string FormatSummaryMarkdown(const std::vector<RunRecord>& runs);

struct PlotOptions {
  std::string gnuplot = "gnuplot";  ///< executable (looked up on PATH)
  bool png = true;
  bool svg = true;
};

/// Writes plots/<scenario>__<plant>_{xy,error}.{png,svg} (and the .dat/.gp they come from).
/// Returns false (with why) if gnuplot could not be run; the data and scripts are written anyway.
bool WritePlots(const std::vector<RunRecord>& runs, const std::filesystem::path& plot_dir,
                const PlotOptions& options, std::string* why);

struct ReportOptions {
  bool plots = true;
  PlotOptions plot;
};

struct ReportResult {
  int runs = 0;
  bool plots_ok = true;
  std::string plot_problem;
};

/// summary.csv, summary.md and plots/ into dir. Throws if dir holds no finished run.
ReportResult WriteReport(const std::filesystem::path& dir, const ReportOptions& options);

}  // namespace softmpc
