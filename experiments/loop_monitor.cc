#include "experiments/loop_monitor.h"

#include <cmath>
#include <stdexcept>

#include "model/arm_data.h"
#include "model/kinematics.h"

namespace softmpc {

const char* detection::Name(int bit) {
  static const char* const kNames[kCount] = {"invalid_frames", "repeated_frames", "outlier_tip",
                                             "stale_observation", "pressure_residual"};
  return bit >= 0 && bit < kCount ? kNames[bit] : "unknown";
}

bool LoopMonitorOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (!(outlier_gate_m > 0 && std::isfinite(outlier_gate_m))) return fail("outlier_gate_m must be > 0");
  if (!(outlier_filter_s > 0 && std::isfinite(outlier_filter_s)))
    return fail("outlier_filter_s must be > 0");
  if (!(pressure_floor_pa > 0 && std::isfinite(pressure_floor_pa)))
    return fail("pressure_floor_pa must be > 0");
  if (!(pressure_lag_margin >= 0 && std::isfinite(pressure_lag_margin)))
    return fail("pressure_lag_margin must be ≥ 0");
  if (!(pressure_filter_s > 0 && std::isfinite(pressure_filter_s)))
    return fail("pressure_filter_s must be > 0");
  return true;
}

LoopMonitor::LoopMonitor(const ArmModel& model, const ActuatorOptions& valves,
                         const LoopMonitorOptions& options)
    : model_(model), data_(model.MakeData()), options_(options), valves_(valves) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("LoopMonitorOptions: " + why);
  const int nc = valves_.num_chambers();
  if (nc > 64) throw std::invalid_argument("LoopMonitor: at most 64 chambers");
  for (int j = 0; j < nc; ++j) lag_s_ += (valves.tau_s[j] + valves.dead_time_s[j]) / nc;
  residual_.setZero(nc);
  rate_.setZero(nc);
  last_pred_.setZero(nc);
  command_.setZero(nc);
}

void LoopMonitor::Reset(const Measurement& first, const Eigen::VectorXd& held_command) {
  const int nc = valves_.num_chambers();
  const bool held_ok = held_command.size() == nc && held_command.allFinite();
  command_.setZero();
  if (first.chamber_pressures.size() == nc && first.chamber_pressures.allFinite())
    command_ = first.chamber_pressures;
  else if (held_ok)
    command_ = held_command;
  valves_.Reset(first.time_s, command_);
  if (held_ok) Commanded(first.time_s, held_command);
  last_pred_ = valves_.pressure();
  residual_.setZero();
  rate_.setZero();
  started_ = false;
  have_offset_ = false;
  tip_offset_.setZero();
  chambers_ = 0;
  last_check_time_ = first.time_s;
}

void LoopMonitor::Commanded(double t, const Eigen::VectorXd& command) {
  if (valves_.Sanitize(command, command_)) valves_.Command(t, command_);
}

std::uint32_t LoopMonitor::Check(const Measurement& m, const Observation& estimate) {
  using namespace detection;
  std::uint32_t flags = 0;
  chambers_ = 0;

  // Frames: valid, new, and consistent with the estimated curvature.
  bool frames_ok = !m.frames.empty();
  for (const auto& f : m.frames) frames_ok = frames_ok && f.matrix().allFinite();
  if (!frames_ok) flags |= kInvalidFrames;
  if (started_ && !(m.time_s > last_frame_time_)) flags |= kRepeatedFrames;
  if (started_ && !(estimate.time_s > last_obs_time_)) flags |= kStaleObservation;
  const double dt = started_ ? m.time_s - last_check_time_ : 0.0;
  // The tip against the estimate of this very frame (a held estimate says nothing of it).
  if (frames_ok && !(flags & (kRepeatedFrames | kStaleObservation)) &&
      estimate.q.size() == model_.nq() &&
      estimate.q.allFinite()) {
    Kinematics(model_, data_, estimate.q);
    const Eigen::Vector3d offset = m.frames.back().translation() - data_.tip;
    if (!have_offset_) {
      tip_offset_ = offset;
      have_offset_ = true;
    } else if ((offset - tip_offset_).norm() > options_.outlier_gate_m) {
      flags |= kOutlierTip;  // the filtered offset does not follow an outlier
    } else if (dt > 0) {
      const double a = std::exp(-dt / options_.outlier_filter_s);
      tip_offset_ = a * tip_offset_ + (1 - a) * offset;
    }
  }

  // Pressures against the valve model driven by the commands sent.
  const int nc = valves_.num_chambers();
  const double t_now = m.time_s > last_check_time_ ? m.time_s : last_check_time_;
  if (t_now > last_check_time_) valves_.Advance(last_check_time_, t_now);
  const double h = t_now - last_check_time_;
  if (m.chamber_pressures.size() == nc && h > 0) {
    const double a = std::exp(-h / options_.pressure_filter_s);
    for (int j = 0; j < nc; ++j) {
      const double pred = valves_.pressure()[j];
      const double meas = m.chamber_pressures[j];
      if (!std::isfinite(meas)) {
        chambers_ |= std::uint64_t{1} << j;  // a sensor that reads NaN is a pressure fault too
        continue;
      }
      residual_[j] = a * residual_[j] + (1 - a) * (meas - pred);
      rate_[j] = a * rate_[j] + (1 - a) * std::abs(pred - last_pred_[j]) / h;
      const double allowed =
          options_.pressure_floor_pa + options_.pressure_lag_margin * lag_s_ * rate_[j];
      if (std::abs(residual_[j]) > allowed) chambers_ |= std::uint64_t{1} << j;
    }
    last_pred_ = valves_.pressure();
  }
  if (chambers_) flags |= kPressureResidual;

  if (!(flags & kRepeatedFrames)) last_frame_time_ = m.time_s;
  if (!(flags & kStaleObservation)) last_obs_time_ = estimate.time_s;
  last_check_time_ = t_now;
  started_ = true;
  return flags;
}

}  // namespace softmpc
