#include "optimal_control/ocp_terms.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "model/kinematics.h"

namespace softmpc {
namespace {

// Σ_i d_i (w[o + i] − r_i)² over one block of the node vector (r = 0 if `ref` is null), adding
// its gradient and (diagonal) Hessian.
double DiagonalQuadratic(const Eigen::VectorXd& d, const Eigen::Ref<const Eigen::VectorXd>& w,
                         int o, const double* ref, Eigen::VectorXd* grad, Eigen::MatrixXd* hess) {
  double value = 0;
  for (int i = 0; i < d.size(); ++i) {
    const double e = w[o + i] - (ref ? ref[i] : 0.0);
    value += d[i] * e * e;
    if (grad) (*grad)[o + i] += 2.0 * d[i] * e;
    if (hess) (*hess)(o + i, o + i) += 2.0 * d[i];
  }
  return value;
}

}  // namespace

TipTrackingTerm::TipTrackingTerm(const ArmModel& model, const Eigen::Vector3d& q_diag,
                                 const Eigen::Vector3d& q_terminal_diag)
    : model_(model), data_(model.MakeData()), q_diag_(q_diag), q_terminal_diag_(q_terminal_diag) {}

void TipTrackingTerm::Setup(const OcpDims& dims) {
  OcpTerm::Setup(dims);
  reference_.assign(dims.horizon + 1, Eigen::Vector3d::Zero());
  WJ_.resize(3, dims.nq);
  H2_.resize(dims.nq, dims.nq);
  qh_.resize(dims.nq);
  if (dims.nq <= 32) eig_ = Eigen::SelfAdjointEigenSolver<SmallMatrix>(dims.nq);
  nodes_.assign(dims.horizon + 1, NodeKinematics{});
  for (NodeKinematics& n : nodes_) {
    n.q.setZero(dims.nq);
    n.J.setZero(3, dims.nq);
    n.plus.assign(dims.nq, Eigen::MatrixXd::Zero(3, dims.nq));
    n.minus.assign(dims.nq, Eigen::MatrixXd::Zero(3, dims.nq));
  }
}

namespace {
constexpr double kSecondOrderStep = 1e-5;  // central differences of the tip Jacobian
}  // namespace

const TipTrackingTerm::NodeKinematics& TipTrackingTerm::KinematicsAt(
    int k, const Eigen::Ref<const Eigen::VectorXd>& q, bool second, bool* kept) {
  NodeKinematics& n = nodes_[k];
  *kept = n.valid && (n.second || !second) && (n.q.array() == q.array()).all();
  if (*kept) return n;
  n.valid = false;
  Kinematics(model_, data_, q);
  n.q = q;
  n.tip = data_.tip;
  n.J = data_.tip_jacobian;
  n.second = second;
  if (second) {
    const double h = kSecondOrderStep;
    for (int j = 0; j < dims_.nq; ++j) {
      qh_ = q;
      qh_[j] += h;
      Kinematics(model_, data_, qh_);
      n.plus[j] = data_.tip_jacobian;
      qh_[j] -= 2 * h;
      Kinematics(model_, data_, qh_);
      n.minus[j] = data_.tip_jacobian;
    }
  }
  n.valid = true;
  return n;
}

void TipTrackingTerm::Prepare(int k, const Eigen::Ref<const Eigen::VectorXd>& w) {
  if (k < 0 || k >= static_cast<int>(nodes_.size())) return;
  bool kept = false;
  KinematicsAt(k, w.head(dims_.nq), second_order_, &kept);
}

void TipTrackingTerm::set_second_order(bool on) {
  if (on && model_.nq() > 32)
    throw std::invalid_argument("tip_second_order: at most 32 curvatures (16 sections)");
  second_order_ = on;
}

bool TipTrackingTerm::SetReference(const ReferencePreview& preview) {
  if (preview.points.empty()) return false;
  for (const auto& p : preview.points)
    if (!p.allFinite()) return false;
  const int n = static_cast<int>(preview.points.size());
  for (std::size_t k = 0; k < reference_.size(); ++k)
    reference_[k] = preview.points[std::min<int>(static_cast<int>(k), n - 1)];
  return true;
}

double TipTrackingTerm::Evaluate(int k, const Eigen::Ref<const Eigen::VectorXd>& w,
                                 Eigen::VectorXd* grad, Eigen::MatrixXd* hess) {
  const int nq = dims_.nq;
  const bool second = hess && second_order_;
  bool kept = false;
  const NodeKinematics& n = KinematicsAt(k, w.head(nq), second, &kept);
  if (kept) ++reused_;
  const Eigen::Vector3d& Qd = (k == dims_.horizon) ? q_terminal_diag_ : q_diag_;
  const Eigen::Vector3d e = n.tip - reference_[k];
  const Eigen::Vector3d Qe = Qd.cwiseProduct(e);
  if (grad) grad->head(nq).noalias() += 2.0 * n.J.transpose() * Qe;
  if (hess) {
    WJ_.noalias() = Qd.asDiagonal() * n.J;
    hess->topLeftCorner(nq, nq).noalias() += 2.0 * n.J.transpose() * WJ_;
  }
  if (second) {
    // Σ_i (Qe)_i ∇²E_i, column j = (J(q + h e_j) − J(q − h e_j))ᵀ Qe / 2h.
    const double h = kSecondOrderStep;
    for (int j = 0; j < nq; ++j) {
      H2_.col(j).noalias() = n.plus[j].transpose() * Qe;
      H2_.col(j).noalias() -= n.minus[j].transpose() * Qe;
      H2_.col(j) /= 2 * h;
    }
    for (int i = 0; i < nq; ++i)
      for (int j = 0; j < i; ++j) H2_(i, j) = H2_(j, i) = 0.5 * (H2_(i, j) + H2_(j, i));
    eig_.compute(H2_);
    if (eig_.info() == Eigen::Success) {
      const auto& V = eig_.eigenvectors();
      const auto& l = eig_.eigenvalues();
      for (int i = 0; i < nq; ++i) {
        if (!(l[i] > 0)) continue;
        for (int a = 0; a < nq; ++a)
          for (int b = 0; b < nq; ++b) (*hess)(a, b) += 2.0 * l[i] * V(a, i) * V(b, i);
      }
    }
  }
  return e.dot(Qe);
}

JointTrackingTerm::JointTrackingTerm(const Eigen::VectorXd& w_diag,
                                     const Eigen::VectorXd& w_terminal_diag)
    : w_diag_(w_diag), w_terminal_diag_(w_terminal_diag) {}

void JointTrackingTerm::Setup(const OcpDims& dims) {
  OcpTerm::Setup(dims);
  reference_.setZero(dims.nq, dims.horizon + 1);
}

double JointTrackingTerm::Evaluate(int k, const Eigen::Ref<const Eigen::VectorXd>& w,
                                   Eigen::VectorXd* grad, Eigen::MatrixXd* hess) {
  const Eigen::VectorXd& W = (k == dims_.horizon) ? w_terminal_diag_ : w_diag_;
  return DiagonalQuadratic(W, w, 0, reference_.col(k).data(), grad, hess);
}

double BlockRegularizationTerm::Evaluate(int, const Eigen::Ref<const Eigen::VectorXd>& w,
                                         Eigen::VectorXd* grad, Eigen::MatrixXd* hess) {
  const int offset = block_ == Block::kVelocity ? dims_.nq : dims_.nx;
  return DiagonalQuadratic(diag_, w, offset, nullptr, grad, hess);
}

double InputRateTerm::Evaluate(int, const Eigen::Ref<const Eigen::VectorXd>& w,
                               Eigen::VectorXd* grad, Eigen::MatrixXd* hess) {
  const int nx = dims_.nx, nu = dims_.nu;
  double value = 0;
  for (int i = 0; i < nu; ++i) {
    const int a = nx + i, b = nx + nu + i;
    const double d = w[a] - w[b];
    value += r_diag_[i] * d * d;
    if (grad) {
      (*grad)[a] += 2.0 * r_diag_[i] * d;
      (*grad)[b] -= 2.0 * r_diag_[i] * d;
    }
    if (hess) {
      (*hess)(a, a) += 2.0 * r_diag_[i];
      (*hess)(b, b) += 2.0 * r_diag_[i];
      (*hess)(a, b) -= 2.0 * r_diag_[i];
      (*hess)(b, a) -= 2.0 * r_diag_[i];
    }
  }
  return value;
}

double InitialStateTerm::Evaluate(int, const Eigen::Ref<const Eigen::VectorXd>& w,
                                  Eigen::VectorXd* grad, Eigen::MatrixXd* hess) {
  return DiagonalQuadratic(w_diag_, w, 0, x_meas_.data(), grad, hess);
}

ObstacleTerm::ObstacleTerm(const ArmModel& model, double weight, double sharpness, bool terminal)
    : model_(model), data_(model.MakeData()), weight_(weight), sharpness_(sharpness),
      terminal_(terminal) {}

void ObstacleTerm::Setup(const OcpDims& dims) {
  OcpTerm::Setup(dims);
  HJ_.resize(3, dims.nq);
}

double ObstacleTerm::Evaluate(int, const Eigen::Ref<const Eigen::VectorXd>& w,
                              Eigen::VectorXd* grad, Eigen::MatrixXd* hess) {
  if (centers_.empty()) return 0;
  const int nq = dims_.nq;
  Kinematics(model_, data_, w.head(nq));
  const auto& J = data_.tip_jacobian;
  double value = 0;
  Eigen::Vector3d g_e = Eigen::Vector3d::Zero();
  Eigen::Matrix3d H_e = Eigen::Matrix3d::Zero();
  for (const auto& o : centers_) {
    const Eigen::Vector3d d = data_.tip - o;
    const double phi = weight_ * std::exp(-sharpness_ * d.squaredNorm());
    value += phi;
    g_e += -2.0 * sharpness_ * phi * d;
    if (convex_hessian_) {
      const double d2 = d.squaredNorm();
      if (d2 > 0)
        H_e += phi * std::max(0.0, 4.0 * sharpness_ * sharpness_ - 2.0 * sharpness_ / d2) * d *
               d.transpose();
    } else {
      H_e += phi * (4.0 * sharpness_ * sharpness_ * d * d.transpose() -
                    2.0 * sharpness_ * Eigen::Matrix3d::Identity());
    }
  }
  if (grad) grad->head(nq).noalias() += J.transpose() * g_e;
  if (hess) {
    HJ_.noalias() = H_e * J;
    hess->topLeftCorner(nq, nq).noalias() += J.transpose() * HJ_;
  }
  return value;
}

}  // namespace softmpc
