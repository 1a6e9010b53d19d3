// The controller-replay check: a controller fed, step by step, the states a real closed-loop log
// recorded and the reference that run tracked, its commands set beside the ones the real
// controller logged. The free-run check (free_run.h) asks whether a plant moves as the real arm
// moved under the real commands; this asks whether a controller commands what the real one
// commanded in the same states, without any plant: whether a replica of the lab's controller is
// that controller.
//
// At every log row k the controller (reset at row 0) sees q_k as logged, q̇_k from the smoothed
// log (the log has no rates), the chamber pressures the log measured at row k or, where it has
// none (the lab's), the command of row k − 1 (what the valves were following; row 0's own at row
// 0), no tip (the controllers use the kinematics of q) and
// the preview r(t_k + jT), j = 0..N, of the reference the run tracked; after Compute() it
// prepares for the next row as the closed loop does. Its command is scored against row k's logged command. The controller keeps
// its own history (its last command for the rate limit, its warm start), as it would on the arm.
#pragma once

#include <Eigen/Core>
#include <string>

#include "controllers/controller.h"
#include "experiments/reference.h"
#include "identification/log.h"
#include "identification/smoothing.h"

namespace softmpc {

struct ControllerReplayOptions {
  SmoothingOptions smoothing{0.1, 3, 3};  ///< for q̇ (half window as the twin's identification)
  bool IsValid(std::string* why) const;
};

struct ControllerReplayResult {
  Eigen::VectorXd time;            ///< s, every row of the log
  Eigen::MatrixXd logged, replica; ///< rows × chambers (Pa): the real command and the replica's
  int fallbacks = 0;               ///< steps the replica fell back (ControllerStats::fallback)
  // Per chamber: RMS of replica − logged (Pa), and the correlation of the two over the rows
  // (NaN where either is constant).
  Eigen::VectorXd rms_difference_pa, correlation;
  double rms_difference_all_pa = 0, rms_logged_pa = 0;
  /// Per chamber index j within a segment and per segment s ≥ 1 (entry (s − 1) · 3 + j): the
  /// correlation of chamber j of segment s with chamber j of segment 0, in the logged and in
  /// the replica's commands: how alike the controller drives its segments.
  Eigen::VectorXd segment_alike_logged, segment_alike_replica;
};

/// Replays `log` (needs q and commanded pressures, in the controller's model layout) through
/// `controller` (reset at row 0) with `reference` the run's reference. Throws
/// std::invalid_argument on a log without q or commands, sizes that do not match the
/// controller's commands, or fewer than 3 rows.
ControllerReplayResult ReplayController(const TimeSeriesLog& log, Controller& controller,
                                        const Reference& reference,
                                        const ControllerReplayOptions& options = {});

/// Pearson correlation of two equally long columns; NaN if either is constant or shorter than 2.
double Correlation(const Eigen::Ref<const Eigen::VectorXd>& a,
                   const Eigen::Ref<const Eigen::VectorXd>& b);

}  // namespace softmpc
