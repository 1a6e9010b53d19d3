// Fault injection (scenario key `faults:`): sensor, estimator and valve faults the
// runner applies between the plant and the estimator/controller, to test that controllers stay
// safe when the loop misbehaves. Each fault is active on [start_s, start_s + duration_s).
//
//   faults:
//     - {type: mocap_dropout, start_s: 2, duration_s: 0.5}   # no new frames: the last one and its time held
//     - {type: nan_frames, start_s: 2, duration_s: 0.1}      # every frame translation NaN
//     - {type: outlier_frames, start_s: 3, duration_s: 0.1, offset_m: 0.05}  # tip frame +x
//     - {type: stale_estimator, start_s: 4, duration_s: 0.5} # the estimate is not updated
//     - {type: stuck_valve, chamber: 0, start_s: 1}          # chamber 0 keeps its pressure
//     - {type: leaking_valve, chamber: 2, start_s: 1, leak_fraction: 0.3}  # applies 70 %
//     - {type: pressure_bias, chamber: 1, bias_pa: 2000}     # its sensor reads +2 kPa
//
// duration_s defaults to the rest of the run, start_s to 0. The log's tip columns stay the
// true tip (metrics are about the arm, not the sensor); p_meas is what the sensors reported.
// meta.json lists each fault with the control steps it was active and those the loop's checks
// (loop_monitor.h) detected it.
// Solver caps are controller options (e.g. max_wall_time_s in controller.options).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "plants/plant.h"

namespace softmpc {

enum class FaultType {
  kMocapDropout,
  kNanFrames,
  kOutlierFrames,
  kStaleEstimator,
  kStuckValve,
  kLeakingValve,
  kPressureBias
};
const char* FaultTypeName(FaultType type);

struct FaultSpec {
  FaultType type = FaultType::kMocapDropout;
  double start_s = 0;
  double duration_s = std::numeric_limits<double>::infinity();
  int chamber = -1;          ///< stuck_valve, leaking_valve, pressure_bias
  double offset_m = 0;       ///< outlier_frames
  double leak_fraction = 0;  ///< leaking_valve, in [0, 1]
  double bias_pa = 0;        ///< pressure_bias
  /// Active at t, or within `grace_s` after its end.
  bool ActiveAt(double t, double grace_s = 0) const {
    return t >= start_s - 1e-12 && t < start_s + duration_s + grace_s - 1e-12;
  }
};

/// Thresholds of the loop's checks (loop_monitor.h); scenario key `monitor:`, same names.
struct LoopMonitorOptions {
  double outlier_gate_m = 0.02;        ///< tip jump beyond the filtered FK offset
  double outlier_filter_s = 0.5;       ///< time constant of the filtered FK offset
  double pressure_floor_pa = 1000;     ///< residual allowed at constant pressure
  double pressure_lag_margin = 1.0;    ///< valves up to (1 + margin)× slower pass
  double pressure_filter_s = 0.2;      ///< time constant of r̄ and |ṗ̂|
  bool IsValid(std::string* why) const;
  bool operator==(const LoopMonitorOptions&) const = default;
};

/// What the loop's checks (loop_monitor.h) saw of a run's faults.
struct FaultDetections {
  /// Per fault: steps its own detector fired (nan_frames: invalid_frames, mocap_dropout:
  /// repeated_frames, outlier_frames: outlier_tip, stale_estimator: stale_observation, valve
  /// and pressure-sensor faults: pressure_residual on their chamber) while it was active or up
  /// to `grace_s` after.
  std::vector<long> detected_steps;
  /// Steps with a detection that no fault active then (or up to grace_s before) explains.
  long false_detections = 0;
  /// Steps each detector fired (detection bit order).
  std::vector<long> per_detector;
};
/// `detections[k]`, `chambers[k]` of step k at time k·period_s (RunResult).
FaultDetections AccountDetections(const std::vector<FaultSpec>& faults, double period_s,
                                  const std::vector<std::uint32_t>& detections,
                                  const std::vector<std::uint64_t>& chambers,
                                  double grace_s = 1.0);

/// Applies a scenario's faults in the loop; cheap pass-through when there are none.
class FaultInjector {
 public:
  explicit FaultInjector(std::vector<FaultSpec> faults);
  bool empty() const { return faults_.empty(); }
  /// Call once per control step at time t (relative to the run's start): counts active faults.
  void BeginStep(double t);
  /// What the sensors deliver at this step, given the plant's measurement.
  const Measurement& Sense(const Measurement& m);
  /// Whether the estimator's previous output is held at this step.
  bool StaleEstimate() const;
  /// The pressures the valves apply for the commanded ones (stuck or leaking chambers).
  const Eigen::VectorXd& Apply(const Eigen::VectorXd& command);
  /// Control steps each fault was active (faults order).
  const std::vector<long>& active_steps() const { return active_; }
  const std::vector<FaultSpec>& faults() const { return faults_; }

 private:
  std::vector<FaultSpec> faults_;
  std::vector<long> active_;
  std::vector<double> stuck_;  ///< per fault: the stuck chamber's pressure (NaN until caught)
  double t_ = 0;
  Measurement sensed_, last_delivered_;
  bool have_delivered_ = false;
  Eigen::VectorXd applied_, last_applied_;
};

}  // namespace softmpc
