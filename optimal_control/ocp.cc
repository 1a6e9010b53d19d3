#include "optimal_control/ocp.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace softmpc {

Ocp::Ocp(const OcpDims& dims) : dims_(dims) {
  if (dims.horizon < 1 || dims.nx < 1 || dims.nu < 1 || dims.nq < 1 || 2 * dims.nq > dims.nx) {
    throw std::invalid_argument("Ocp: invalid dimensions");
  }
  const int N = dims.horizon, nx = dims.nx, nu = dims.nu, nw = dims.node_size();
  const int nz = dims.num_vars();
  u_prev = Eigen::VectorXd::Zero(nu);
  z_lower = Eigen::VectorXd::Constant(nz, -kInfinity);
  z_upper = Eigen::VectorXd::Constant(nz, kInfinity);
  variable_scale = Eigen::VectorXd::Ones(nz);
  node_index_.assign(N + 1, std::vector<int>(nw, -1));
  for (int k = 0; k <= N; ++k) {
    for (int i = 0; i < nx; ++i) node_index_[k][i] = dims.x_offset(k) + i;
    if (k < N)
      for (int i = 0; i < nu; ++i) node_index_[k][nx + i] = dims.u_offset(k) + i;
    if (k > 0)
      for (int i = 0; i < nu; ++i) node_index_[k][nx + nu + i] = dims.u_offset(k - 1) + i;
  }
  // Union of the lower-triangular node blocks, each global (row, col) once.
  Eigen::MatrixXi slot = Eigen::MatrixXi::Constant(nz, nz, -1);
  node_hess_slot_.assign(N + 1, Eigen::MatrixXi::Constant(nw, nw, -1));
  for (int k = 0; k <= N; ++k) {
    for (int i = 0; i < nw; ++i) {
      for (int j = 0; j < nw; ++j) {
        int r = node_index_[k][i], c = node_index_[k][j];
        if (r < 0 || c < 0) continue;
        if (r < c) std::swap(r, c);
        if (slot(r, c) < 0) {
          slot(r, c) = static_cast<int>(hess_rows_.size());
          hess_rows_.push_back(r);
          hess_cols_.push_back(c);
        }
        if (i >= j) node_hess_slot_[k](i, j) = slot(r, c);
      }
    }
  }
  w_.resize(nw);
  node_grad_.resize(nw);
  node_hess_.resize(nw, nw);
}

void Ocp::AddTerm(std::unique_ptr<OcpTerm> term) {
  term->Setup(dims_);
  terms_.push_back(std::move(term));
}

void Ocp::NodeVector(int k, const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::VectorXd* w) const {
  const int nx = dims_.nx, nu = dims_.nu, N = dims_.horizon;
  w->segment(0, nx) = z.segment(dims_.x_offset(k), nx);
  if (k < N) {
    w->segment(nx, nu) = z.segment(dims_.u_offset(k), nu);
  } else {
    w->segment(nx, nu).setZero();
  }
  if (k > 0) {
    w->segment(nx + nu, nu) = z.segment(dims_.u_offset(k - 1), nu);
  } else {
    w->segment(nx + nu, nu) = u_prev;
  }
}

double Ocp::EvaluateNode(int k, const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::VectorXd* grad,
                         Eigen::MatrixXd* hess) {
  const int N = dims_.horizon;
  NodeVector(k, z, &w_);
  if (grad) grad->setZero();
  if (hess) hess->setZero();
  double cost = 0;
  for (auto& term : terms_) {
    if (!term->ActiveAt(k, N)) continue;
    cost += term->Evaluate(k, w_, grad, hess);
  }
  return cost;
}

void Ocp::PrepareNodes(const Eigen::Ref<const Eigen::VectorXd>& z, int first) {
  const int N = dims_.horizon;
  for (int k = std::max(0, first); k <= N; ++k) {
    NodeVector(k, z, &w_);
    for (auto& term : terms_)
      if (term->ActiveAt(k, N)) term->Prepare(k, w_);
  }
}

double Ocp::Evaluate(const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::VectorXd* grad,
                     double* hessian_values) {
  const int N = dims_.horizon, nw = dims_.node_size();
  double cost = 0;
  if (grad) grad->setZero(dims_.num_vars());
  if (hessian_values) std::fill(hessian_values, hessian_values + hessian_nonzeros(), 0.0);
  for (int k = 0; k <= N; ++k) {
    cost += EvaluateNode(k, z, grad ? &node_grad_ : nullptr, hessian_values ? &node_hess_ : nullptr);
    if (grad) {
      for (int i = 0; i < nw; ++i) {
        const int g = node_index_[k][i];
        if (g >= 0) (*grad)[g] += node_grad_[i];
      }
    }
    if (hessian_values) {
      for (int j = 0; j < nw; ++j) {
        for (int i = j; i < nw; ++i) {
          const int s = node_hess_slot_[k](i, j);
          if (s < 0) continue;
          // A node entry (i, j) with i ≠ j whose global indices coincide cannot occur: a node's
          // variables are distinct.
          hessian_values[s] += node_hess_(i, j);
        }
      }
    }
  }
  return cost;
}

void Ocp::ConstraintValues(const Eigen::Ref<const Eigen::VectorXd>& z,
                           Eigen::Ref<Eigen::VectorXd> g) const {
  g.setZero();
  const auto& c = constraints;
  for (int e = 0; e < c.num_nonzeros(); ++e) g[c.row[e]] += c.value[e] * z[c.col[e]];
}

double Ocp::SoftPenalty(const Eigen::Ref<const Eigen::VectorXd>& z, const Eigen::VectorXd* dz,
                        double* slope) const {
  const auto& c = constraints;
  const int m = c.num_rows();
  if (slope) *slope = 0;
  if (c.soft_quadratic.size() != m || c.soft_linear.size() != m) return 0;
  g_scratch_.resize(m);
  ConstraintValues(z, g_scratch_);
  if (dz) {
    dg_scratch_.resize(m);
    ConstraintValues(*dz, dg_scratch_);
  }
  double value = 0;
  for (int r = 0; r < m; ++r) {
    if (!c.soft(r)) continue;
    const double Z = c.soft_quadratic[r], zeta = c.soft_linear[r];
    const double over = g_scratch_[r] - c.upper[r], under = c.lower[r] - g_scratch_[r];
    const double xi = std::max({0.0, over, under});
    value += (0.5 * Z * xi + zeta) * xi;
    if (!dz || !slope) continue;
    // dξ along dz: +dg above the upper side, −dg below the lower, and at a side itself only an
    // outward move counts (one-sided derivative).
    const double dg = dg_scratch_[r];
    double dxi = 0;
    if (over > 0) {
      dxi = dg;
    } else if (under > 0) {
      dxi = -dg;
    } else {
      if (over == 0) dxi = std::max(dxi, dg);
      if (under == 0) dxi = std::max(dxi, -dg);
    }
    *slope += (Z * xi + zeta) * dxi;
  }
  return value;
}

double Ocp::MaxViolation(const Eigen::Ref<const Eigen::VectorXd>& z) const {
  if (!z.allFinite() || z.size() != dims_.num_vars()) return kInfinity;
  double v = 0;
  for (int i = 0; i < z.size(); ++i) {
    v = std::max(v, (z_lower[i] - z[i]) / variable_scale[i]);
    v = std::max(v, (z[i] - z_upper[i]) / variable_scale[i]);
  }
  const int m = constraints.num_rows();
  g_scratch_.resize(m);
  ConstraintValues(z, g_scratch_);
  row_scale_scratch_.setZero(m);
  for (int e = 0; e < constraints.num_nonzeros(); ++e) {
    double& s = row_scale_scratch_[constraints.row[e]];
    s = std::max(s, std::abs(constraints.value[e]) * variable_scale[constraints.col[e]]);
  }
  for (int r = 0; r < m; ++r) {
    if (constraints.soft(r)) continue;
    const double s = row_scale_scratch_[r] > 0 ? row_scale_scratch_[r] : 1.0;
    v = std::max(v, (constraints.lower[r] - g_scratch_[r]) / s);
    v = std::max(v, (g_scratch_[r] - constraints.upper[r]) / s);
  }
  return v;
}

}  // namespace softmpc
