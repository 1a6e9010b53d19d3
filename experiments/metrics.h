// Metrics of one run, computed from its log alone (plus the scenario's obstacles, reference
// corners and limits), so that `softmpc report` recomputes them from files.
//
// Only rows with time_s ≥ skip_s count (the tracking metrics, lag, clearance); limit
// violations, deadline misses and fallbacks count over the whole run.
//   e_k            = ‖tip_k − ref_k‖ (3-D);  in-plane: the same after removing the component
//                    along the reference plane normal n
//   rmse_m         = sqrt(mean e_k²);  max_err_m = max e_k;  rmse_plane_m, max_err_plane_m
//   mean_lag_s     = the shift τ ∈ [0, max_lag_s] minimising the RMS of tip(t) − ref(t − τ),
//                    over the rows where both are logged, refined by a parabola through the
//                    best shift and its neighbours (a tip that follows the reference τ late
//                    gives τ)
//   min_clearance_m = min over rows and obstacles of the tip's signed distance from the
//                    obstacle (model/obstacle.h; ‖tip − c_i‖ − r_i for a sphere; NaN without
//                    obstacles)
//   obstacle_hits  = rows with the tip inside an obstacle (clearance < 0)
//   min_arm_clearance_m = min over rows, obstacles and points along the arm of
//                    d_i(x) − ρ(x), d_i the signed distance: the whole arm at the logged q (the
//                    model's kinematics; every section at quarters of its length, eighths with
//                    a non-sphere obstacle, and each connector end), ρ the arm's radius there
//                    (NaN without obstacles or without the arm)
//   arm_obstacle_hits = rows with any point of the arm inside an obstacle by that measure
//   rmse_away_m    = the RMSE over the rows whose reference lies more than away_margin_m
//                    outside every obstacle (by the signed distance) (NaN without obstacles): the tracking where no
//                    obstacle is in the way
//   path_ratio     = Σ‖tip_k − tip_{k−1}‖ / Σ‖ref_k − ref_{k−1}‖ over consecutive counted rows
//                    (NaN when the reference moves less than 1 µm): 1 when the tip follows
//                    the reference's path, > 1 when it zig-zags, chatters or limit-cycles
//   contacts       = rows whose control interval saw at least one plant contact
//   limit_violations = rows whose commanded chamber pressures are non-finite, of the wrong
//                    size, or outside [−tol, p_max + tol]
//   solve_ms_p50/p99/max: percentiles of solve_ms (linear interpolation between order
//                    statistics, "type 7")
//   capped_solves  = rows whose solver status is iteration_limit or time_limit (the solve hit a
//                    cap; whether the controller still used its answer is its `fallback`)
//   overruns       = rows whose solve_ms is longer than the control period, whatever the
//                    delay model (deadline_misses counts only the commands a compute-delay
//                    model dropped)
//   plant_failures = 1 if the plant failed or the run ended early (set from the run's
//                    meta.json by the runner and the report, not from the log)
//   corner_overshoot_m (square references, NaN otherwise): for every corner passage c with
//                    incoming direction d and time t_c, max over rows with
//                    t ∈ [t_c − edge_time/2, t_c + edge_time/4] of (tip − c)·d; the largest
//                    over corners. Positive = the tip ran past the corner line in the direction
//                    it came from, while approaching the corner or just after turning it (later
//                    deviations from the outgoing edge are tracking error, not overshoot).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "experiments/reference.h"
#include "experiments/run_log.h"
#include "experiments/scenario.h"
#include "model/arm_model.h"

namespace softmpc {

struct MetricsOptions {
  double skip_s = 0;
  double max_lag_s = 2;
  double p_max_pa = 0;
  double limit_tolerance_pa = 1e-6;
  double control_period_s = 0;  ///< for overruns; 0: none counted
  Eigen::Vector3d plane_normal = Eigen::Vector3d::UnitZ();
  std::vector<ObstacleSpec> obstacles;
  std::vector<CornerPassage> corners;
  /// The arm whose coordinates the log's q is in (whole-arm clearance); null: not computed.
  std::shared_ptr<const ArmModel> arm;
  double away_margin_m = 0.05;  ///< rmse_away_m: reference this far outside every obstacle
};

/// Metric options of a scenario (p_max from its components or its metadata).
MetricsOptions MetricsOptionsFor(const Scenario& scenario, double p_max_pa);

struct RunMetrics {
  int samples = 0;
  double rmse_m = NAN, max_err_m = NAN;
  double rmse_plane_m = NAN, max_err_plane_m = NAN;
  double mean_lag_s = NAN;
  double min_clearance_m = NAN;
  int obstacle_hits = 0;
  double min_arm_clearance_m = NAN;
  int arm_obstacle_hits = 0;
  double rmse_away_m = NAN;
  int contacts = 0;
  int limit_violations = 0;
  double solve_ms_p50 = NAN, solve_ms_p99 = NAN, solve_ms_max = NAN;
  int deadline_misses = 0;
  int fallbacks = 0;
  int capped_solves = 0;
  int overruns = 0;
  int plant_failures = 0;
  double corner_overshoot_m = NAN;
  double path_ratio = NAN;
};

RunMetrics ComputeMetrics(const RunLog& log, const MetricsOptions& options);

/// Throws std::runtime_error naming `source`, the log line and column when metrics cannot be
/// computed from `log`: no rows, a time, reference, tip or solve time that is not finite, or
/// time that does not increase from row to row, or a reference or tip beyond ±1 km (finite but
/// absurd: its square would overflow).
void CheckLogForMetrics(const RunLog& log, const std::string& source);

/// Percentile p ∈ [0, 1] of values by linear interpolation between order statistics; NaN if
/// empty.
double Percentile(std::vector<double> values, double p);

}  // namespace softmpc
