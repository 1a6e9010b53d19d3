#include "experiments/faults.h"

#include <cmath>

namespace softmpc {

const char* FaultTypeName(FaultType type) {
  switch (type) {
    case FaultType::kMocapDropout:
      return "mocap_dropout";
    case FaultType::kNanFrames:
      return "nan_frames";
    case FaultType::kOutlierFrames:
      return "outlier_frames";
    case FaultType::kStaleEstimator:
      return "stale_estimator";
    case FaultType::kStuckValve:
      return "stuck_valve";
    case FaultType::kLeakingValve:
      return "leaking_valve";
    case FaultType::kPressureBias:
      return "pressure_bias";
  }
  return "?";
}

FaultInjector::FaultInjector(std::vector<FaultSpec> faults)
    : faults_(std::move(faults)), active_(faults_.size(), 0), stuck_(faults_.size(), NAN) {}

void FaultInjector::BeginStep(double t) {
  t_ = t;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    if (faults_[i].ActiveAt(t)) ++active_[i];
  }
}

const Measurement& FaultInjector::Sense(const Measurement& m) {
  if (faults_.empty()) return m;
  sensed_ = m;
  bool dropped = false;
  for (const auto& f : faults_) {
    if (!f.ActiveAt(t_)) continue;
    switch (f.type) {
      case FaultType::kMocapDropout:
        dropped = true;
        break;
      case FaultType::kNanFrames:
        for (auto& frame : sensed_.frames) frame.translation().setConstant(NAN);
        break;
      case FaultType::kOutlierFrames:
        if (!sensed_.frames.empty()) sensed_.frames.back().translation().x() += f.offset_m;
        break;
      case FaultType::kPressureBias:
        if (f.chamber >= 0 && f.chamber < sensed_.chamber_pressures.size())
          sensed_.chamber_pressures[f.chamber] += f.bias_pa;
        break;
      default:
        break;
    }
  }
  if (dropped && have_delivered_) {
    sensed_.frames = last_delivered_.frames;  // no new frame: the last one is all there is
  } else {
    last_delivered_.frames = sensed_.frames;
    have_delivered_ = true;
  }
  return sensed_;
}

bool FaultInjector::StaleEstimate() const {
  for (const auto& f : faults_) {
    if (f.type == FaultType::kStaleEstimator && f.ActiveAt(t_)) return true;
  }
  return false;
}

const Eigen::VectorXd& FaultInjector::Apply(const Eigen::VectorXd& command) {
  if (faults_.empty()) return command;
  if (last_applied_.size() != command.size()) last_applied_ = command;
  applied_ = command;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    if (f.chamber < 0 || f.chamber >= applied_.size() || !f.ActiveAt(t_)) continue;
    if (f.type == FaultType::kStuckValve) {
      if (std::isnan(stuck_[i])) stuck_[i] = last_applied_[f.chamber];  // where it stuck
      applied_[f.chamber] = stuck_[i];
    } else if (f.type == FaultType::kLeakingValve) {
      applied_[f.chamber] *= 1 - f.leak_fraction;
    }
  }
  last_applied_ = applied_;
  return applied_;
}

}  // namespace softmpc
