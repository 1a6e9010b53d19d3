#include "optimal_control/dare.h"

#include <cmath>

namespace softmpc {

bool DareOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (max_doubling_iterations < 1) return fail("max_doubling_iterations must be ≥ 1");
  if (max_refinement_steps < 0) return fail("max_refinement_steps must be ≥ 0");
  if (max_value_iterations < 0) return fail("max_value_iterations must be ≥ 0");
  if (!(tolerance > 0)) return fail("tolerance must be > 0");
  return true;
}

const char* ToString(DareStatus status) {
  switch (status) {
    case DareStatus::kConverged: return "converged";
    case DareStatus::kFallbackConverged: return "fallback_converged";
    case DareStatus::kNotConverged: return "not_converged";
    case DareStatus::kInvalidInput: return "invalid_input";
  }
  return "unknown";
}

double DareRelativeResidual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                            const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                            const Eigen::MatrixXd& P) {
  const Eigen::MatrixXd BtPA = B.transpose() * P * A;
  const Eigen::MatrixXd S = R + B.transpose() * P * B;
  const Eigen::MatrixXd res =
      A.transpose() * P * A - BtPA.transpose() * S.partialPivLu().solve(BtPA) + Q - P;
  return res.norm() / std::max(1.0, P.norm());
}

void DareSolver::Resize(int n, int m) {
  if (n == n_ && m == m_) return;
  n_ = n;
  m_ = m;
  for (Eigen::MatrixXd* M : {&Ak_, &Gk_, &Hk_, &W_, &WA_, &WG_, &tmp_, &tmp2_, &Ac_, &Qc_, &X_, &Y_})
    M->resize(n, n);
  Rinv_Bt_.resize(m, n);
  BtP_.resize(m, n);
  BtPA_.resize(m, n);
  SinvBtPA_.resize(m, n);
  KtR_.resize(n, m);
  res_.resize(n, n);
  S_.resize(m, m);
  lu_n_ = Eigen::PartialPivLU<Eigen::MatrixXd>(n);
  lu_m_ = Eigen::PartialPivLU<Eigen::MatrixXd>(m);
}

bool DareSolver::Doubling(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                          const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R, Eigen::MatrixXd* P,
                          int* iterations) {
  lu_m_.compute(R);
  Rinv_Bt_.noalias() = lu_m_.solve(B.transpose());
  Ak_ = A;
  Gk_.noalias() = B * Rinv_Bt_;
  Hk_ = Q;
  for (int it = 0; it < options_.max_doubling_iterations; ++it) {
    *iterations = it + 1;
    W_.setIdentity();
    W_.noalias() += Gk_ * Hk_;
    lu_n_.compute(W_);
    WA_.noalias() = lu_n_.solve(Ak_);   // W⁻¹ A_k
    WG_.noalias() = lu_n_.solve(Gk_);   // W⁻¹ G_k
    if (!WA_.allFinite() || !WG_.allFinite()) return false;
    // H_{k+1} = H_k + A_kᵀ H_k W⁻¹ A_k
    tmp_.noalias() = Hk_ * WA_;
    tmp2_.noalias() = Ak_.transpose() * tmp_;
    const double dH = tmp2_.norm();
    Hk_ += tmp2_;
    Symmetrize(&Hk_);
    // G_{k+1} = G_k + A_k W⁻¹ G_k A_kᵀ
    tmp_.noalias() = Ak_ * WG_;
    Gk_.noalias() += tmp_ * Ak_.transpose();
    // A_{k+1} = A_k W⁻¹ A_k
    tmp_.noalias() = Ak_ * WA_;
    Ak_ = tmp_;
    if (!Hk_.allFinite()) return false;
    if (dH <= 1e-15 * std::max(1.0, Hk_.norm())) break;
  }
  *P = Hk_;
  return true;
}

void DareSolver::Gain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                      const Eigen::MatrixXd& R, const Eigen::MatrixXd& P, Eigen::MatrixXd* K) {
  BtP_.noalias() = B.transpose() * P;
  S_ = R;
  S_.noalias() += BtP_ * B;
  lu_m_.compute(S_);
  BtPA_.noalias() = BtP_ * A;
  K->resize(m_, n_);
  K->noalias() = lu_m_.solve(BtPA_);
  *K *= -1.0;
}

void DareSolver::Symmetrize(Eigen::MatrixXd* M) {
  tmp_ = M->transpose();
  *M += tmp_;
  *M *= 0.5;
}

double DareSolver::Residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                            const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                            const Eigen::MatrixXd& P) {
  // DareRelativeResidual in the preallocated buffers.
  BtP_.noalias() = B.transpose() * P;
  S_ = R;
  S_.noalias() += BtP_ * B;
  lu_m_.compute(S_);
  BtPA_.noalias() = BtP_ * A;
  SinvBtPA_.noalias() = lu_m_.solve(BtPA_);
  tmp_.noalias() = P * A;
  res_.noalias() = A.transpose() * tmp_;
  res_.noalias() -= BtPA_.transpose() * SinvBtPA_;
  res_ += Q;
  res_ -= P;
  return res_.norm() / std::max(1.0, P.norm());
}

bool DareSolver::NewtonStep(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                            const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R, Eigen::MatrixXd* P,
                            Eigen::MatrixXd* K) {
  // Stein equation X = A_cᵀ X A_c + Q + KᵀRK with A_c = A + B K, by Smith doubling.
  Ac_ = A;
  Ac_.noalias() += B * (*K);
  Qc_ = Q;
  KtR_.noalias() = K->transpose() * R;
  Qc_.noalias() += KtR_ * (*K);
  X_ = Qc_;
  for (int it = 0; it < options_.max_doubling_iterations; ++it) {
    tmp_.noalias() = X_ * Ac_;
    Y_.noalias() = Ac_.transpose() * tmp_;
    X_ += Y_;
    tmp_.noalias() = Ac_ * Ac_;
    Ac_ = tmp_;
    if (!X_.allFinite()) return false;
    if (Y_.norm() <= 1e-17 * std::max(1.0, X_.norm())) break;
  }
  *P = X_;
  Symmetrize(P);
  Gain(A, B, R, *P, K);
  return P->allFinite() && K->allFinite();
}

bool DareSolver::ValueIteration(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                                Eigen::MatrixXd* P, int* iterations) {
  *P = Q;
  for (int it = 0; it < options_.max_value_iterations; ++it) {
    *iterations = it + 1;
    BtP_.noalias() = B.transpose() * (*P);
    S_ = R;
    S_.noalias() += BtP_ * B;
    lu_m_.compute(S_);
    tmp_.noalias() = (*P) * A;
    X_.noalias() = A.transpose() * tmp_;
    BtPA_.noalias() = BtP_ * A;
    SinvBtPA_.noalias() = lu_m_.solve(BtPA_);
    X_.noalias() -= BtPA_.transpose() * SinvBtPA_;
    X_ += Q;
    Symmetrize(&X_);
    if (!X_.allFinite()) return false;
    const double d = (X_ - *P).norm();
    *P = X_;
    if (d <= 1e-15 * std::max(1.0, P->norm())) return true;
  }
  return true;
}

DareResult DareSolver::Solve(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                             const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                             Eigen::MatrixXd* P, Eigen::MatrixXd* K) {
  DareResult result;
  const int n = static_cast<int>(A.rows()), m = static_cast<int>(B.cols());
  if (A.cols() != n || B.rows() != n || Q.rows() != n || Q.cols() != n || R.rows() != m ||
      R.cols() != m || n == 0 || m == 0 || !A.allFinite() || !B.allFinite() || !Q.allFinite() ||
      !R.allFinite()) {
    result.status = DareStatus::kInvalidInput;
    return result;
  }
  Resize(n, m);
  P->resize(n, n);
  int iterations = 0;
  bool ok = Doubling(A, B, Q, R, P, &iterations);
  result.iterations = iterations;
  if (ok) {
    Gain(A, B, R, *P, K);
    result.relative_residual = Residual(A, B, Q, R, *P);
    for (int s = 0; s < options_.max_refinement_steps &&
                    !(result.relative_residual <= options_.tolerance);
         ++s) {
      if (!NewtonStep(A, B, Q, R, P, K)) break;
      result.relative_residual = Residual(A, B, Q, R, *P);
      ++result.iterations;
    }
    if (std::isfinite(result.relative_residual) && result.relative_residual <= 1e3 * options_.tolerance) {
      result.status = DareStatus::kConverged;
      return result;
    }
  }
  // Fallback: value iteration.
  if (ValueIteration(A, B, Q, R, P, &iterations)) {
    Gain(A, B, R, *P, K);
    result.iterations += iterations;
    result.relative_residual = Residual(A, B, Q, R, *P);
    if (std::isfinite(result.relative_residual) && result.relative_residual <= 1e3 * options_.tolerance) {
      result.status = DareStatus::kFallbackConverged;
      return result;
    }
  }
  result.status = DareStatus::kNotConverged;
  return result;
}

}  // namespace softmpc
