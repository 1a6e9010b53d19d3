// Reports from run directories (experiments/suite_runner.h layout): summary.csv with one row
// per run, summary.md with the controllers side by side, plots (PNG and SVG, by gnuplot as a
// subprocess; PlotKinds): the tip's xy path against the reference with the obstacles drawn, the
// tracking error (mm), the tip height, chamber pressures against their limits, q and q̇, and
// the solve time against the period; the arm's still strip per scenario × plant; and
// summary.html, the tables, claims, plots and strips in one page (reports/html.h). Metrics are recomputed from each run's log.csv and meta.json.
//
// summary.csv columns (one row per run, in suite order):
//   scenario, controller, solver, plant, seed, run, samples, rmse_m, max_err_m, rmse_plane_m,
//   max_err_plane_m, mean_lag_s, solve_ms_p50, solve_ms_p99, solve_ms_max, limit_violations,
//   deadline_misses, fallbacks, min_clearance_m, obstacle_hits, contacts, corner_overshoot_m,
//   path_ratio, plant_status, plant_failures, capped_solves, overruns, detections,
//   false_detections, sweep, sweep_value, min_arm_clearance_m, arm_obstacle_hits, rmse_away_m
// (plant_failures: 1 if the plant failed or the run ended early; capped_solves: solves that hit
// an iteration or time cap; overruns: solves longer than the control period — metrics.h;
// detections: steps the loop's checks flagged, false_detections: those no injected fault
// explains — experiments/loop_monitor.h; -1 for a run that recorded no checks.)
// (sweep, sweep_value: the run's sweep label, empty when not swept; a swept report also writes
// sweep.csv and the plots against the swept value, reports/sweep_plot.h; the whole-arm
// clearance and the RMSE away from the obstacles: metrics.h.)
// A log metrics cannot be computed from (no rows, non-finite time/reference/tip/solve time,
// time not increasing) is refused with the file, line and column (CheckLogForMetrics).
// Undefined values (no obstacles: clearance; not a square: corner overshoot) are written "nan".
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "experiments/metrics.h"
#include "experiments/run_log.h"
#include "experiments/scenario.h"
#include "reports/arm_picture_options.h"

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
  int width_px = 900, height_px = 700;  ///< one single-panel plot
  int key_px = 60, title_px = 40;       ///< multi-panel plots: room for the key and the title
  bool arm_strips = true;  ///< also the arm's still strip per scenario × plant (WriteArmStrips)
  ArmPictureOptions arm;   ///< how the strips are drawn (its gnuplot is replaced by ours)
  int jobs = 0;            ///< gnuplot processes at once for the plots (0: one per core)
  /// Called with a line to show as the plots are drawn (about every tenth of them); unset: none.
  std::function<void(const std::string&)> progress;
};

/// The plots of each scenario × plant: plots/<scenario>__<plant>_<kind>.{png,svg}.
struct PlotKind {
  std::string kind, caption;
};
const std::vector<PlotKind>& PlotKinds();
/// "<scenario>__<plant>", the stem of that group's plot files.
std::string PlotStem(const std::string& scenario, const std::string& plant);

/// Writes plots/<scenario>__<plant>_<kind>.{png,svg} for every kind of PlotKinds() (and the .dat/
/// .gp they come from): the first seed of each controller, one colour per controller across the
/// whole set of runs (ControllerColour, controllers in first-appearance order); errors in mm,
/// pressures in kPa. Returns false (with why) if gnuplot could not be run; the data and scripts
/// are written anyway.
bool WritePlots(const std::vector<RunRecord>& runs, const std::filesystem::path& plot_dir,
                const PlotOptions& options, std::string* why);

/// "<scenario>__<plant>_arm.png": the arm strip of a group.
std::string ArmStripFile(const std::string& scenario, const std::string& plant);
/// Per scenario × plant, the arm's still strip (reports/arm_pictures.h WriteArmStrip): one row
/// per controller (its first seed, its colour). A group whose arm cannot be drawn (arm file
/// missing, log q columns not the arm's) is skipped with a line in notes; false with why if
/// gnuplot failed.
bool WriteArmStrips(const std::vector<RunRecord>& runs, const std::filesystem::path& plot_dir,
                    const PlotOptions& options, std::vector<std::string>* notes, std::string* why);

struct ReportOptions {
  bool plots = true;
  PlotOptions plot;
  std::string claims_markdown;  ///< claims to show in summary.html ("" : none; paper figures)
};

struct ReportResult {
  int runs = 0;
  bool plots_ok = true;
  std::string plot_problem;
  std::vector<std::string> notes;  ///< pictures left out and why (shown in summary.html)
};

/// summary.csv, summary.md, plots/ and summary.html (reports/html.h) into dir. Throws if dir
/// holds no finished run.
ReportResult WriteReport(const std::filesystem::path& dir, const ReportOptions& options);

}  // namespace softmpc
