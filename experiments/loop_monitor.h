// The loop's own checks: each control step, before the controller sees the estimate,
// the runner asks the LoopMonitor what it can see is wrong with the sensors and the valves.
// Nothing here knows which faults were injected; the faults are told apart by what they do:
//
//   invalid_frames     a motion-capture frame with a non-finite pose (the estimator keeps its
//                      last q and q̇; the tip is withheld from the controller);
//   repeated_frames    no new frame: the measurement is not newer than the last one;
//   outlier_tip        the measured tip departs from the forward kinematics of the estimated q
//                      by more than `outlier_gate_m` beyond its slowly filtered offset (the
//                      tip is withheld from the controller);
//   stale_observation  the estimate handed to the controller is not newer than the last one;
//   pressure_residual  a chamber's measured pressure departs from what its valve model (the
//                      controller's arm file: lag τ and dead time T_d) predicts for the commands
//                      sent: |r̄| > floor + margin·(τ + T_d)·|ṗ̂|, r̄ and |ṗ̂| filtered over
//                      `pressure_filter_s` (the second term allows a valve up to (1 + margin)
//                      times slower than modelled without an alarm).
//
// The thresholds are the scenario's `monitor:` (LoopMonitorOptions, faults.h). Flags are bits of
// one word per step; a pressure residual also names its chambers (bit j =
// chamber j). AccountDetections (faults.h) matches them against the injected faults.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "controllers/controller.h"
#include "experiments/faults.h"
#include "model/arm_data.h"
#include "model/arm_model.h"
#include "plants/actuator.h"
#include "plants/plant.h"

namespace softmpc {

namespace detection {
constexpr std::uint32_t kInvalidFrames = 1u << 0;
constexpr std::uint32_t kRepeatedFrames = 1u << 1;
constexpr std::uint32_t kOutlierTip = 1u << 2;
constexpr std::uint32_t kStaleObservation = 1u << 3;
constexpr std::uint32_t kPressureResidual = 1u << 4;
constexpr int kCount = 5;
/// "invalid_frames", … for bit i (i < kCount).
const char* Name(int bit);
}  // namespace detection

class LoopMonitor {
 public:
  /// `valves` is the controller's valve model (the arm file's), not the plant's.
  LoopMonitor(const ArmModel& model, const ActuatorOptions& valves,
              const LoopMonitorOptions& options = {});

  /// Starts at the first measurement (pressures predicted from the measured ones) and the
  /// command the valves hold then.
  void Reset(const Measurement& first, const Eigen::VectorXd& held_command);
  /// Checks step k: the sensors' measurement and the estimate the controller will get. Returns
  /// the detection bits; pressure_chambers() names the chambers of a pressure residual.
  std::uint32_t Check(const Measurement& m, const Observation& estimate);
  /// The command the valves receive from time t on (the commanded one: valve faults are what
  /// the monitor looks for, so never the faulted pressures).
  void Commanded(double t, const Eigen::VectorXd& command);

  std::uint64_t pressure_chambers() const { return chambers_; }

 private:
  ArmModel model_;
  ArmData data_;
  LoopMonitorOptions options_;
  Actuator valves_;
  double lag_s_ = 0;  ///< mean τ + T_d of the chambers
  bool started_ = false;
  double last_frame_time_ = 0, last_obs_time_ = 0, last_check_time_ = 0;
  bool have_offset_ = false;
  Eigen::Vector3d tip_offset_ = Eigen::Vector3d::Zero();
  Eigen::VectorXd residual_, rate_, last_pred_;
  Eigen::VectorXd command_;  ///< sanitized command buffer (no allocation per step)
  std::uint64_t chambers_ = 0;
};

}  // namespace softmpc
