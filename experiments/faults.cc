#include "experiments/faults.h"

#include <cmath>

#include "experiments/loop_monitor.h"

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
        for (auto& frame : sensed_.previous_frames) frame.translation().setConstant(NAN);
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
    // No new frame: the last one, with its time, is all there is (pressures stay fresh).
    sensed_.frames = last_delivered_.frames;
    sensed_.previous_frames = last_delivered_.previous_frames;
    sensed_.time_s = last_delivered_.time_s;
  } else {
    last_delivered_.frames = sensed_.frames;
    last_delivered_.previous_frames = sensed_.previous_frames;
    last_delivered_.time_s = sensed_.time_s;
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

namespace {

// The detection bits fault `f` explains, and the one that counts as detecting it.
std::uint32_t Explains(const FaultSpec& f, std::uint32_t* own) {
  using namespace detection;
  switch (f.type) {
    case FaultType::kNanFrames: *own = kInvalidFrames; return kInvalidFrames;
    case FaultType::kMocapDropout:  // no new frame: the estimate is not newer either
      *own = kRepeatedFrames;
      return kRepeatedFrames | kStaleObservation;
    case FaultType::kOutlierFrames: *own = kOutlierTip; return kOutlierTip;
    case FaultType::kStaleEstimator: *own = kStaleObservation; return kStaleObservation;
    case FaultType::kStuckValve:
    case FaultType::kLeakingValve:
    case FaultType::kPressureBias: *own = kPressureResidual; return kPressureResidual;
  }
  *own = 0;
  return 0;
}

}  // namespace

FaultDetections AccountDetections(const std::vector<FaultSpec>& faults, double period_s,
                                  const std::vector<std::uint32_t>& detections,
                                  const std::vector<std::uint64_t>& chambers, double grace_s) {
  FaultDetections out;
  out.detected_steps.assign(faults.size(), 0);
  out.per_detector.assign(detection::kCount, 0);
  for (std::size_t k = 0; k < detections.size(); ++k) {
    const std::uint32_t flags = detections[k];
    if (!flags) continue;
    for (int b = 0; b < detection::kCount; ++b)
      if (flags & (1u << b)) ++out.per_detector[b];
    const double t = static_cast<double>(k) * period_s;
    const std::uint64_t ch = k < chambers.size() ? chambers[k] : 0;
    std::uint32_t explained = 0;
    std::uint64_t explained_chambers = 0;
    for (std::size_t i = 0; i < faults.size(); ++i) {
      const FaultSpec& f = faults[i];
      if (!f.ActiveAt(t, grace_s)) continue;
      std::uint32_t own = 0;
      const std::uint32_t bits = Explains(f, &own);
      const bool pressure = own == detection::kPressureResidual;
      const std::uint64_t mine = pressure && f.chamber >= 0 && f.chamber < 64
                                     ? std::uint64_t{1} << f.chamber
                                     : 0;
      if ((flags & own) && (!pressure || (ch & mine))) ++out.detected_steps[i];
      explained |= pressure ? 0u : bits;
      explained_chambers |= mine;
    }
    std::uint32_t unexplained = flags & ~explained & ~detection::kPressureResidual;
    if ((flags & detection::kPressureResidual) && (ch & ~explained_chambers))
      unexplained |= detection::kPressureResidual;
    if (unexplained) ++out.false_detections;
  }
  return out;
}

}  // namespace softmpc
