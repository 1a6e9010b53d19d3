#include "plants/estimator.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace softmpc {

void CurvatureFromFrames(const ArmModel& model, const std::vector<Eigen::Isometry3d>& frames,
                         Eigen::Ref<Eigen::VectorXd> q) {
  const int nseg = model.num_segments();
  if (static_cast<int>(frames.size()) != nseg + 1) {
    throw std::invalid_argument("CurvatureFromFrames: expected " + std::to_string(nseg + 1) +
                                " frames, got " + std::to_string(frames.size()));
  }
  for (int s = 0; s < nseg; ++s) {
    const Eigen::Matrix3d rel = frames[s].linear().transpose() * frames[s + 1].linear();
    Eigen::Quaterniond quat(rel);
    if (quat.w() < 0) quat.coeffs() = -quat.coeffs();
    const Eigen::Vector3d v = quat.vec();
    const double sn = v.norm();
    // ω = v · angle / sin(angle/2), angle = 2 atan2(|v|, w); the ratio → 2/w as |v| → 0.
    const double scale = sn > 1e-12 ? 2.0 * std::atan2(sn, quat.w()) / sn : 2.0 / quat.w();
    const Eigen::Vector3d omega = scale * v;
    const int nsec = model.params().segments[s].sections;
    const int first = model.first_section(s);
    for (int i = 0; i < nsec; ++i) {
      q[2 * (first + i)] = -omega.y() / nsec;
      q[2 * (first + i) + 1] = omega.x() / nsec;
    }
  }
}

StateEstimator::StateEstimator(const ArmModel& model, const EstimatorOptions& options)
    : model_(model), options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("EstimatorOptions: " + why);
  q_ = Eigen::VectorXd::Zero(model.nq());
  dq_ = q_;
  q_prev_ = q_;
}

void StateEstimator::Reset() {
  initialized_ = false;
  q_.setZero();
  dq_.setZero();
}

bool StateEstimator::Update(const Measurement& m) {
  if (static_cast<int>(m.frames.size()) != model_.num_segments() + 1) {
    throw std::invalid_argument("StateEstimator: expected " +
                                std::to_string(model_.num_segments() + 1) + " frames, got " +
                                std::to_string(m.frames.size()));
  }
  for (const auto& f : m.frames)
    if (!f.matrix().allFinite()) return false;  // a broken frame: keep the last estimate
  CurvatureFromFrames(model_, m.frames, q_);
  if (!initialized_) {
    dq_.setZero();
  } else if (m.time_s > t_prev_) {
    const double dt = m.time_s - t_prev_;
    const double a = std::exp(-2.0 * std::numbers::pi * options_.derivative_cutoff_hz * dt);
    dq_ = a * dq_ + (1.0 - a) * (q_ - q_prev_) / dt;
  } else {
    return true;  // same sample again: keep the previous reference point
  }
  q_prev_ = q_;
  t_prev_ = m.time_s;
  initialized_ = true;
  return true;
}

}  // namespace softmpc
