#include "plants/estimator.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <stdexcept>

#include "model/kinematics.h"

namespace softmpc {

namespace {

Eigen::Vector3d Vee(const Eigen::Matrix3d& m) { return {m(2, 1), m(0, 2), m(1, 0)}; }

// The end pose of segment s relative to its base at the sections' curvatures x (2S), with the
// residual against the measured pose and its Jacobian (rows: position, L·rotation).
void SegmentResidual(const ArmModel& model, int s, const Eigen::Ref<const Eigen::VectorXd>& x,
                     const Eigen::Isometry3d& measured, CurvatureFitWorkspace& w) {
  const auto& sp = model.params().segments[s];
  const int nsec = sp.sections, first = model.first_section(s);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  for (int i = 0; i < nsec; ++i) {
    SectionTransform& st = w.sections[i];
    SectionKinematics(model.section_length(first + i), x[2 * i], x[2 * i + 1], &st);
    w.section_base[i] = pose;
    pose.translation() += pose.linear() * st.t;
    pose.linear() = pose.linear() * st.R;
  }
  pose.translation() += pose.linear() * Eigen::Vector3d(0, 0, -sp.connector_length_m);
  const double L = sp.length_m;
  const Eigen::Matrix3d& Rm = measured.linear();
  const Eigen::Matrix3d& R = pose.linear();
  w.r.head<3>() = pose.translation() - measured.translation();
  w.r.tail<3>() = 0.5 * L * Vee(Rm.transpose() * R - R.transpose() * Rm);
  for (int i = 0; i < nsec; ++i) {
    const SectionTransform& st = w.sections[i];
    const Eigen::Isometry3d& base = w.section_base[i];
    const Eigen::Matrix3d tip_rotation = base.linear() * st.R;
    const Eigen::Vector3d local =
        tip_rotation.transpose() * (pose.translation() - base.translation() - base.linear() * st.t);
    const Eigen::Matrix3d after = tip_rotation.transpose() * R;  // R_{i+1}..R_S
    for (int k = 0; k < 2; ++k) {
      const Eigen::Matrix3d dR = base.linear() * st.dR[k] * after;
      w.J.col(2 * i + k).head<3>() = base.linear() * (st.dt[k] + st.dR[k] * local);
      w.J.col(2 * i + k).tail<3>() = 0.5 * L * Vee(Rm.transpose() * dR - dR.transpose() * Rm);
    }
  }
}

// Levenberg-Marquardt on the segment's sections, from x: a step is kept only if it lowers the
// residual, the damping shrinking after a kept step and growing after a refused one.
void FitSegment(const ArmModel& model, int s, const Eigen::Isometry3d& measured,
                Eigen::Ref<Eigen::VectorXd> x, CurvatureFitWorkspace& w) {
  const int n = static_cast<int>(x.size());
  auto J = w.J.leftCols(n);
  auto H = w.H.topLeftCorner(n, n);
  auto g = w.g.head(n);
  auto step = w.step.head(n);
  auto trial = w.trial.head(n);
  SegmentResidual(model, s, x, measured, w);
  double cost = w.r.squaredNorm();
  double lambda = -1;
  constexpr int kMaxEvaluations = 40;
  for (int it = 0; it < kMaxEvaluations && cost > 1e-30; ++it) {
    // w.J and w.r belong to x here.
    H.noalias() = J.transpose() * J;
    g.noalias() = J.transpose() * w.r;
    const double scale = H.diagonal().maxCoeff() + 1e-300;
    if (lambda < 0) lambda = 1e-6 * scale;
    H.diagonal().array() += lambda;
    w.ldlt.compute(H);
    step = w.ldlt.solve(-g);
    if (!step.allFinite()) return;
    trial = x + step;
    SegmentResidual(model, s, trial, measured, w);
    const double trial_cost = w.r.squaredNorm();
    if (trial_cost < cost) {
      x = trial;
      cost = trial_cost;
      lambda = std::max(lambda / 10, 1e-14 * scale);
      if (step.cwiseAbs().maxCoeff() < 1e-14) return;
    } else {
      lambda *= 10;
      if (lambda > 1e10 * scale) return;
      SegmentResidual(model, s, x, measured, w);  // back to x's residual and Jacobian
    }
  }
}

}  // namespace

CurvatureFitWorkspace::CurvatureFitWorkspace(const ArmModel& model) {
  int most = 1;
  for (const auto& seg : model.params().segments) most = std::max(most, seg.sections);
  sections.resize(most);
  section_base.resize(most);
  J.resize(6, 2 * most);
  H.resize(2 * most, 2 * most);
  r.resize(6);
  g.resize(2 * most);
  step.resize(2 * most);
  trial.resize(2 * most);
  ldlt = Eigen::LDLT<Eigen::MatrixXd>(2 * most);
}

void CurvatureFromFrames(const ArmModel& model, const std::vector<Eigen::Isometry3d>& frames,
                         Eigen::Ref<Eigen::VectorXd> q, CurvatureFitWorkspace* workspace) {
  const int nseg = model.num_segments();
  if (static_cast<int>(frames.size()) != nseg + 1) {
    throw std::invalid_argument("CurvatureFromFrames: expected " + std::to_string(nseg + 1) +
                                " frames, got " + std::to_string(frames.size()));
  }
  std::optional<CurvatureFitWorkspace> own;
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
    if (nsec == 1) continue;
    if (workspace == nullptr) {
      if (!own) own.emplace(model);
      workspace = &*own;
    }
    FitSegment(model, s, frames[s].inverse() * frames[s + 1], q.segment(2 * first, 2 * nsec),
               *workspace);
  }
}

StateEstimator::StateEstimator(const ArmModel& model, const EstimatorOptions& options)
    : model_(model), options_(options), fit_(model) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("EstimatorOptions: " + why);
  q_ = Eigen::VectorXd::Zero(model.nq());
  dq_ = q_;
  q_prev_ = q_;
  q_frames_before_ = q_;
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
  const bool from_frames = options_.velocity == EstimatorOptions::Velocity::kFrames;
  if (from_frames && (m.previous_frames.size() != m.frames.size() ||
                      !(m.previous_interval_s > 0))) {
    throw std::invalid_argument(
        "StateEstimator: velocity: frames needs measurements with previous frames and a "
        "positive previous_interval_s (the twin's measurement.velocity_interval_s); this one "
        "has " + std::to_string(m.previous_frames.size()) + " previous frames");
  }
  for (const auto& f : m.frames)
    if (!f.matrix().allFinite()) return false;  // a broken frame: keep the last estimate
  if (from_frames)
    for (const auto& f : m.previous_frames)
      if (!f.matrix().allFinite()) return false;
  CurvatureFromFrames(model_, m.frames, q_, &fit_);
  if (from_frames) {
    CurvatureFromFrames(model_, m.previous_frames, q_frames_before_, &fit_);
    dq_ = (q_ - q_frames_before_) / m.previous_interval_s;
  } else if (!initialized_) {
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
