#include "controllers/task_space.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "common/strict_reader.h"
#include "model/kinematics.h"

namespace softmpc {

namespace {

// σ / (σ² + δ), δ = 0 for σ ≥ threshold, else (1 − (σ/threshold)²)·damping².
double DampedReciprocal(double s, double threshold, double damping) {
  const double r = threshold > 0 ? s / threshold : 1.0;
  const double delta = s >= threshold ? 0.0 : (1 - r * r) * damping * damping;
  const double den = s * s + delta;
  return den > 0 ? s / den : 0.0;
}

}  // namespace

DampedPseudoInverseSolver::DampedPseudoInverseSolver(int rows, int cols)
    : svd_(rows, cols, Eigen::ComputeThinU | Eigen::ComputeThinV),
      sd_(std::min(rows, cols)),
      v_sd_(cols, std::min(rows, cols)) {}

void DampedPseudoInverseSolver::Compute(const Eigen::MatrixXd& a, double threshold,
                                        double damping, Eigen::MatrixXd& out) {
  svd_.compute(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& s = svd_.singularValues();
  for (Eigen::Index i = 0; i < s.size(); ++i) sd_(i) = DampedReciprocal(s(i), threshold, damping);
  v_sd_.noalias() = svd_.matrixV() * sd_.asDiagonal();
  out.noalias() = v_sd_ * svd_.matrixU().transpose();
}

void DampedPseudoInverse(const Eigen::MatrixXd& a, double threshold, double damping,
                         Eigen::MatrixXd& out) {
  DampedPseudoInverseSolver solver(static_cast<int>(a.rows()), static_cast<int>(a.cols()));
  solver.Compute(a, threshold, damping, out);
}

Eigen::Matrix3d DampedInverse(const Eigen::Matrix3d& m, double threshold, double damping) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(m);
  Eigen::Vector3d w;
  for (int i = 0; i < 3; ++i)
    w(i) = DampedReciprocal(std::max(eig.eigenvalues()(i), 0.0), threshold, damping);
  return eig.eigenvectors() * w.asDiagonal() * eig.eigenvectors().transpose();
}

Eigen::Vector3d TipVelocityProductAcceleration(const ArmModel& model, ArmData& data,
                                               const Eigen::Ref<const Eigen::VectorXd>& q,
                                               const Eigen::Ref<const Eigen::VectorXd>& dq,
                                               Eigen::VectorXd& scratch_q) {
  const double n = dq.lpNorm<Eigen::Infinity>();
  if (!(n > 0)) return Eigen::Vector3d::Zero();
  const double h = 1e-5 / n;
  scratch_q = q + h * dq;
  Kinematics(model, data, scratch_q);
  Eigen::Vector3d plus = data.tip_jacobian * dq;
  scratch_q = q - h * dq;
  Kinematics(model, data, scratch_q);
  const Eigen::Vector3d minus = data.tip_jacobian * dq;
  return (plus - minus) / (2 * h);
}

bool ReferenceDerivatives(const ReferencePreview& preview, double period, Eigen::Vector3d* r,
                          Eigen::Vector3d* dr, Eigen::Vector3d* ddr) {
  const auto& p = preview.points;
  if (p.empty() || !p[0].allFinite()) return false;
  *r = p[0];
  dr->setZero();
  ddr->setZero();
  if (p.size() >= 3 && p[1].allFinite() && p[2].allFinite()) {
    *dr = (-3 * p[0] + 4 * p[1] - p[2]) / (2 * period);
    *ddr = (p[0] - 2 * p[1] + p[2]) / (period * period);
  } else if (p.size() == 2 && p[1].allFinite()) {
    *dr = (p[1] - p[0]) / period;
  }
  return true;
}

bool PotentialFieldOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (!(strength_m2ps2 >= 0)) return fail("potential_field.strength_m2ps2 must be >= 0");
  if (!(cutoff_m > 0)) return fail("potential_field.cutoff_m must be > 0");
  if (!(radius_m >= 0)) return fail("potential_field.radius_m must be >= 0");
  return true;
}

Eigen::Vector3d PotentialFieldAcceleration(const std::vector<FieldSphere>& spheres,
                                           const PotentialFieldOptions& options,
                                           const Eigen::Vector3d& tip) {
  constexpr double kMinDistance_m = 1e-3;
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  for (const FieldSphere& s : spheres) {
    const Eigen::Vector3d diff = tip - s.centre;
    const double norm = diff.norm();
    if (!(norm > 0)) continue;  // at the centre: no direction to push in
    const double d = norm - s.radius_m;
    if (d >= options.cutoff_m) continue;
    a += options.strength_m2ps2 / std::max(d, kMinDistance_m) * diff / norm;
  }
  return a;
}

bool TorqueCommandOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (!(period_s > 0)) return fail("period_s must be > 0");
  if (!(du_max_pa_per_s > 0)) return fail("du_max_pa_per_s must be > 0");
  return true;
}

void ReadTorqueCommandOptions(StrictReader& r, TorqueCommandOptions* o) {
  r.Read("period_s", &o->period_s, Positive(10.0));
  r.Read("du_max_pa_per_s", &o->du_max_pa_per_s, Positive(1e9));
}

TorqueController::TorqueController(const ArmModel& model, const TorqueCommandOptions& options)
    : model_(model), data_(model.MakeData()), command_options_(options), statics_(model_),
      limiter_(model, options.du_max_pa_per_s * options.period_s, 0.0) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("TorqueCommandOptions: " + why);
  tau_.setZero(model.nq());
  u_law_.setZero(model.nu());
  u_prev_.setZero(model.nu());
  u_cand_.setZero(model.nu());
  command_.pseudo_pressures.setZero(model.nu());
  command_.chamber_pressures.setZero(model.num_chambers());
}

void TorqueController::Reset(const Observation& first) {
  stats_ = ControllerStats();
  limiter_.FromMeasured(first.chamber_pressures, u_prev_);
  command_.pseudo_pressures = u_prev_;
  limiter_.ToChambers(u_prev_, command_.chamber_pressures);
  tau_.setZero();
  u_law_ = u_prev_;
  ResetLaw(first);
}

Eigen::Vector3d TorqueController::TipOf(const Observation& now) const {
  return now.tip.allFinite() ? now.tip : data_.tip;
}

void TorqueController::AddGravityElastic(const Eigen::Ref<const Eigen::VectorXd>& q,
                                         Eigen::VectorXd& tau) const {
  tau += data_.g;
  tau.noalias() += model_.K() * q;
}

const Command& TorqueController::Compute(const Observation& now, const ReferencePreview& ref) {
  const auto t0 = std::chrono::steady_clock::now();
  stats_.fallback = false;
  stats_.iterations = 0;
  const int nq = model_.nq();
  bool ok = now.q.size() == nq && now.dq.size() == nq && now.q.allFinite() && now.dq.allFinite();
  if (ok) {
    tau_.setZero();
    ok = Law(now, ref, tau_) && tau_.allFinite();
  }
  if (ok) {
    u_law_.noalias() = statics_.a_solve * tau_;
    ok = u_law_.allFinite();
  }
  if (ok) {
    u_cand_ = u_law_;
    stats_.status = SolveStatus::kSolved;
  } else {
    u_cand_ = u_prev_;
    u_law_ = u_prev_;
    stats_.status = SolveStatus::kInvalidInput;
    stats_.fallback = true;
    ++stats_.fallback_count;
  }
  stats_.saturated = limiter_.Apply(u_prev_, u_cand_);
  if (ok) AfterLimit(u_law_, u_cand_);
  FinishStep(limiter_, u_cand_, u_prev_, command_, stats_, t0);
  return command_;
}

}  // namespace softmpc
