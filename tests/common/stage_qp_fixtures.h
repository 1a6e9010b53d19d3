// Random and constructed stage-wise QPs (optimal_control/riccati_qp.h) and the dense KKT
// reference the QP solvers are checked against (tests/optimal_control: riccati_qp_test,
// condensed_qp_test). Header-only: every function is inline.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "optimal_control/riccati_qp.h"

namespace softmpc::qp_fixtures {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

struct Rng {
  explicit Rng(unsigned seed) : gen(seed) {}
  double Uniform(double lo, double hi) { return std::uniform_real_distribution<>(lo, hi)(gen); }
  int Int(int lo, int hi) { return std::uniform_int_distribution<>(lo, hi)(gen); }
  Eigen::MatrixXd Normal(int r, int c) {
    std::normal_distribution<> n;
    Eigen::MatrixXd m(r, c);
    for (int i = 0; i < r * c; ++i) m.data()[i] = n(gen);
    return m;
  }
  std::mt19937 gen;
};

// Random dynamics and a positive definite stage Hessian [Q Sᵀ; S R]; no constraints.
inline StageQp RandomDynamics(Rng& rng, const std::vector<int>& nx, const std::vector<int>& nu,
                              const std::vector<int>& ng) {
  StageQp qp;
  qp.Resize(nx, nu, ng);
  for (int k = 0; k <= qp.horizon; ++k) {
    if (k < qp.horizon) {
      qp.A[k] = rng.Normal(nx[k + 1], nx[k]) * (0.9 / std::sqrt(nx[k]));
      qp.A[k].diagonal().array() += 0.5;
      qp.B[k] = rng.Normal(nx[k + 1], nu[k]) * 0.5;
      qp.b[k] = rng.Normal(nx[k + 1], 1) * 0.1;
    }
    const int n = nx[k] + nu[k];
    const Eigen::MatrixXd M = rng.Normal(n, n);
    Eigen::MatrixXd H = 0.3 * M * M.transpose() / n;
    H.diagonal().array() += 0.2;
    qp.Q[k] = H.topLeftCorner(nx[k], nx[k]);
    qp.S[k] = H.bottomLeftCorner(nu[k], nx[k]);
    qp.R[k] = H.bottomRightCorner(nu[k], nu[k]);
    qp.q[k] = rng.Normal(nx[k], 1);
    qp.r[k] = rng.Normal(nu[k], 1);
    qp.C[k] = rng.Normal(ng[k], nx[k]);
    qp.D[k] = rng.Normal(ng[k], nu[k]);
  }
  return qp;
}

// Random stage sizes: stage 0 with its own nx, nu_N = 0.
inline void RandomSizes(Rng& rng, int N, std::vector<int>* nx, std::vector<int>* nu,
                        std::vector<int>* ng) {
  nx->assign(N + 1, 0), nu->assign(N + 1, 0), ng->assign(N + 1, 0);
  const int nx_rest = rng.Int(3, 5);
  for (int k = 0; k <= N; ++k) {
    (*nx)[k] = k == 0 ? rng.Int(2, 3) : nx_rest + (k == N ? rng.Int(0, 1) : 0);
    (*nu)[k] = k == N ? 0 : rng.Int(1, 3);
    (*ng)[k] = rng.Int(0, 3);
  }
}

// Dense KKT system of the equality-constrained QP given by the dynamics and the constraints
// the IPM reports active (multiplier > slack); soft rows with ξ > λ_ξ keep ξ as a variable
// with cost ½Zξ² + zξ. Solved by LU; the result is compared with the IPM solution.
struct DenseCheck {
  double primal_error = 0, dual_error = 0, scale = 1;
  double strictness = 1e300,
         rcond = 0;  // min over sides of max(λ, slack): ~0 means a degenerate row
  int active = 0, inactive = 0, soft_violated = 0;
  bool full_rank = false;
};

// With compare, the active set is still sol's but compare's values are checked against the
// dense solution (e.g. a polished point, which may have λ = slack = 0 sides, against the active
// set of a tight IPM solve).
inline DenseCheck CheckAgainstDenseKkt(const StageQp& qp, const RiccatiQpSolution& sol,
                                       const RiccatiQpSolution* compare = nullptr) {
  const RiccatiQpSolution& val = compare ? *compare : sol;
  const int N = qp.horizon;
  std::vector<int> off(N + 1);
  int n = 0;
  for (int k = 0; k <= N; ++k) off[k] = n, n += qp.nx[k] + qp.nu[k];
  // Soft rows with a positive slack get a ξ column.
  std::vector<std::vector<int>> xi_col(N + 1);
  DenseCheck out;
  for (int k = 0; k <= N; ++k) {
    xi_col[k].assign(qp.ng[k], -1);
    for (int j = 0; j < qp.ng[k]; ++j) {
      const bool soft = qp.soft_quadratic[k][j] > 0 || qp.soft_linear[k][j] > 0;
      const double lam_xi = qp.soft_quadratic[k][j] * sol.slack[k][j] + qp.soft_linear[k][j] -
                            sol.lam_g_lo[k][j] - sol.lam_g_hi[k][j];
      if (soft) out.strictness = std::min(out.strictness, std::max(sol.slack[k][j], lam_xi));
      if (soft && sol.slack[k][j] > lam_xi) xi_col[k][j] = n++;
    }
  }
  // Rows: each active side is (coefficients over the variables, right-hand side, multiplier
  // predicted by the IPM in the sign of the dense Lagrangian f + νᵀ(E y − e)).
  struct Row {
    Eigen::VectorXd e;
    double rhs, nu_ipm;
  };
  std::vector<Row> rows;
  Eigen::VectorXd y(n);
  for (int k = 0; k <= N; ++k) {
    y.segment(off[k], qp.nx[k]) = val.x[k];
    y.segment(off[k] + qp.nx[k], qp.nu[k]) = val.u[k];
    for (int j = 0; j < qp.ng[k]; ++j)
      if (xi_col[k][j] >= 0) y[xi_col[k][j]] = val.slack[k][j];
  }
  for (int k = 0; k < N; ++k)
    for (int i = 0; i < qp.nx[k + 1]; ++i) {
      Row row{Eigen::VectorXd::Zero(n), -qp.b[k][i], val.pi[k][i]};
      row.e.segment(off[k], qp.nx[k]) = qp.A[k].row(i).transpose();
      row.e.segment(off[k] + qp.nx[k], qp.nu[k]) = qp.B[k].row(i).transpose();
      row.e[off[k + 1] + i] = -1;
      rows.push_back(row);
    }
  for (int k = 0; k <= N; ++k) {
    const int nx = qp.nx[k], nu = qp.nu[k];
    for (int i = 0; i < nx + nu + qp.ng[k]; ++i) {
      Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
      double lo, hi, lam_lo, lam_hi, xi = 0, vlo, vhi;
      int col = -1;
      if (i < nx) {
        g[off[k] + i] = 1;
        lo = qp.x_lo[k][i], hi = qp.x_hi[k][i];
        lam_lo = sol.lam_x_lo[k][i], lam_hi = sol.lam_x_hi[k][i];
        vlo = val.lam_x_lo[k][i], vhi = val.lam_x_hi[k][i];
      } else if (i < nx + nu) {
        g[off[k] + i] = 1;
        lo = qp.u_lo[k][i - nx], hi = qp.u_hi[k][i - nx];
        lam_lo = sol.lam_u_lo[k][i - nx], lam_hi = sol.lam_u_hi[k][i - nx];
        vlo = val.lam_u_lo[k][i - nx], vhi = val.lam_u_hi[k][i - nx];
      } else {
        const int j = i - nx - nu;
        g.segment(off[k], nx) = qp.C[k].row(j).transpose();
        g.segment(off[k] + nx, nu) = qp.D[k].row(j).transpose();
        lo = qp.g_lo[k][j], hi = qp.g_hi[k][j];
        lam_lo = sol.lam_g_lo[k][j], lam_hi = sol.lam_g_hi[k][j];
        vlo = val.lam_g_lo[k][j], vhi = val.lam_g_hi[k][j];
        xi = sol.slack[k][j];
        col = xi_col[k][j];
        if (col >= 0) ++out.soft_violated;
      }
      const double a =
          g.head(off[N] + qp.nx[N] + qp.nu[N]).dot(y.head(off[N] + qp.nx[N] + qp.nu[N]));
      if (lo == hi) {  // equality: one row, multiplier λ_hi − λ_lo
        rows.push_back({g, lo, vhi - vlo});
        ++out.active;
        continue;
      }
      for (int side = 0; side < 2; ++side) {
        const double bound = side == 0 ? lo : hi, lam = side == 0 ? lam_lo : lam_hi;
        const double vlam = side == 0 ? vlo : vhi;
        if (!std::isfinite(bound)) continue;
        const double slack = side == 0 ? a + xi - lo : hi + xi - a;
        out.strictness = std::min(out.strictness, std::max(lam, slack));
        if (lam > slack) {
          Row row{g, bound, side == 0 ? -vlam : vlam};
          if (col >= 0) row.e[col] = side == 0 ? 1 : -1;
          rows.push_back(row);
          ++out.active;
        } else {
          ++out.inactive;
          out.dual_error = std::max(out.dual_error, vlam);  // an inactive multiplier is 0
        }
      }
    }
  }
  // ξ ≥ 0 bounds of soft rows with ξ = 0 are encoded by leaving ξ out.
  const int m = static_cast<int>(rows.size());
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + m, n + m);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + m), nu_ipm(m);
  for (int k = 0; k <= N; ++k) {
    const int nx = qp.nx[k], nu = qp.nu[k], o = off[k];
    K.block(o, o, nx, nx) = qp.Q[k];
    K.block(o + nx, o, nu, nx) = qp.S[k];
    K.block(o, o + nx, nx, nu) = qp.S[k].transpose();
    K.block(o + nx, o + nx, nu, nu) = qp.R[k];
    rhs.segment(o, nx) = -qp.q[k];
    rhs.segment(o + nx, nu) = -qp.r[k];
    for (int j = 0; j < qp.ng[k]; ++j)
      if (xi_col[k][j] >= 0) {
        K(xi_col[k][j], xi_col[k][j]) = qp.soft_quadratic[k][j];
        rhs[xi_col[k][j]] = -qp.soft_linear[k][j];
      }
  }
  for (int i = 0; i < m; ++i) {
    K.block(n + i, 0, 1, n) = rows[i].e.transpose();
    K.block(0, n + i, n, 1) = rows[i].e;
    rhs[n + i] = rows[i].rhs;
    nu_ipm[i] = rows[i].nu_ipm;
  }
  Eigen::FullPivLU<Eigen::MatrixXd> lu(K);
  out.full_rank = lu.rank() == n + m;
  out.rcond = lu.rcond();
  const Eigen::VectorXd z = lu.solve(rhs);
  out.scale = std::max({1.0, z.lpNorm<Eigen::Infinity>()});
  out.primal_error = (z.head(n) - y).lpNorm<Eigen::Infinity>() / out.scale;
  out.dual_error =
      std::max(out.dual_error, (z.tail(m) - nu_ipm).lpNorm<Eigen::Infinity>()) / out.scale;
  return out;
}

// Random bounds and rows around the unconstrained optimum scale: some active, some not.
inline void AddRandomConstraints(Rng& rng, StageQp* qp, bool with_soft) {
  for (int k = 0; k <= qp->horizon; ++k) {
    for (int i = 0; i < qp->nx[k]; ++i)
      if (rng.Uniform(0, 1) < 0.4) {
        qp->x_lo[k][i] = -rng.Uniform(0.05, 1.0);
        qp->x_hi[k][i] = rng.Uniform(0.05, 1.0);
      }
    for (int i = 0; i < qp->nu[k]; ++i) {
      qp->u_lo[k][i] = -rng.Uniform(0.1, 0.6);
      if (rng.Uniform(0, 1) < 0.7) qp->u_hi[k][i] = rng.Uniform(0.1, 0.6);
    }
    for (int j = 0; j < qp->ng[k]; ++j) {
      qp->g_hi[k][j] = rng.Uniform(0.1, 1.0);
      if (rng.Uniform(0, 1) < 0.5) qp->g_lo[k][j] = -rng.Uniform(0.1, 1.0);
      if (with_soft && rng.Uniform(0, 1) < 0.5) {
        qp->g_hi[k][j] = rng.Uniform(-0.2, 0.2);  // likely violated: a positive slack
        qp->soft_quadratic[k][j] = rng.Uniform(1, 10);
        qp->soft_linear[k][j] = rng.Uniform(0, 0.5);
      }
    }
  }
}

// A KKT point chosen first: x*, u* on the dynamics, one active side per stage (bound, row or a
// soft row, violated or just touching), π*, λ* > 0; then q, r are set so stationarity holds.
// With degenerate, every stage also gets an x bound exactly at x* with a zero multiplier (weakly
// active: the IPM ends with λ ≈ s ≈ √μ there, so the active-set guess can go either way).
struct ConstructedKkt {
  StageQp qp;
  std::vector<Eigen::VectorXd> x, u, pi, lx_lo, lx_hi, lu_lo, lu_hi, lg_lo, lg_hi, xi;
};

inline ConstructedKkt MakeConstructedKkt(unsigned seed, bool degenerate = false) {
  Rng rng(seed);
  const int N = rng.Int(3, 8);
  std::vector<int> nx, nu, ng;
  RandomSizes(rng, N, &nx, &nu, &ng);
  for (int k = 0; k <= N; ++k) ng[k] = std::max(ng[k], 1);
  ConstructedKkt c;
  c.qp = RandomDynamics(rng, nx, nu, ng);
  StageQp& qp = c.qp;
  auto& x = c.x;
  auto& u = c.u;
  auto& pi = c.pi;
  x.resize(N + 1), u.resize(N + 1), pi.resize(N), c.xi.resize(N + 1);
  x[0] = rng.Normal(nx[0], 1) * 0.5;
  for (int k = 0; k <= N; ++k) {
    u[k] = rng.Normal(nu[k], 1) * 0.5;
    if (k < N) {
      x[k + 1] = qp.A[k] * x[k] + qp.B[k] * u[k] + qp.b[k];
      pi[k] = rng.Normal(nx[k + 1], 1);
    }
  }
  for (auto* v : {&c.lx_lo, &c.lx_hi, &c.lu_lo, &c.lu_hi, &c.lg_lo, &c.lg_hi}) v->resize(N + 1);
  auto &lx_lo = c.lx_lo, &lx_hi = c.lx_hi, &lu_lo = c.lu_lo, &lu_hi = c.lu_hi, &lg_lo = c.lg_lo,
       &lg_hi = c.lg_hi, &xi = c.xi;
  for (int k = 0; k <= N; ++k) {
    xi[k].setZero(ng[k]);
    lx_lo[k].setZero(nx[k]), lx_hi[k].setZero(nx[k]), lu_lo[k].setZero(nu[k]);
    lu_hi[k].setZero(nu[k]), lg_lo[k].setZero(ng[k]), lg_hi[k].setZero(ng[k]);
    const Eigen::VectorXd g = qp.C[k] * x[k] + qp.D[k] * u[k];
    // Inactive everywhere with a margin first.
    for (int i = 0; i < nx[k]; ++i) {
      qp.x_lo[k][i] = x[k][i] - rng.Uniform(0.2, 1);
      qp.x_hi[k][i] = x[k][i] + rng.Uniform(0.2, 1);
    }
    for (int i = 0; i < nu[k]; ++i) {
      qp.u_lo[k][i] = u[k][i] - rng.Uniform(0.2, 1);
      qp.u_hi[k][i] = u[k][i] + rng.Uniform(0.2, 1);
    }
    for (int j = 0; j < ng[k]; ++j) {
      qp.g_lo[k][j] = g[j] - rng.Uniform(0.2, 1);
      qp.g_hi[k][j] = g[j] + rng.Uniform(0.2, 1);
    }
    // One active side per stage, cycling through the kinds.
    const int kind = (k + seed) % 5;
    const double lam = rng.Uniform(0.5, 2);
    if (kind == 0) {
      qp.x_lo[k][0] = x[k][0];
      lx_lo[k][0] = lam;
    } else if (kind == 1 && nu[k] > 0) {
      qp.u_hi[k][0] = u[k][0];
      lu_hi[k][0] = lam;
    } else if (kind == 2) {
      qp.g_hi[k][0] = g[0];
      lg_hi[k][0] = lam;
    } else if (kind == 3) {  // soft and violated: ξ* > 0, λ = Zξ* + z
      const double Z = rng.Uniform(1, 5), z = rng.Uniform(0.1, 1);
      qp.soft_quadratic[k][0] = Z, qp.soft_linear[k][0] = z;
      xi[k][0] = rng.Uniform(0.1, 0.5);
      qp.g_lo[k][0] = g[0] + xi[k][0];
      lg_lo[k][0] = Z * xi[k][0] + z;
    } else {  // soft, touching with ξ* = 0 and 0 < λ < z (so λ_ξ = z − λ > 0)
      const double z = rng.Uniform(1, 2);
      qp.soft_quadratic[k][0] = 1, qp.soft_linear[k][0] = z;
      qp.g_hi[k][0] = g[0];
      lg_hi[k][0] = 0.5 * z;
    }
    if (degenerate) qp.x_hi[k][nx[k] - 1] = x[k][nx[k] - 1];  // active, multiplier 0
    // Stationarity: q = −(Qx + Sᵀu + Aᵀπ_k − π_{k−1} − Gᵀ(λ_lo − λ_hi)), r likewise.
    const Eigen::VectorXd ln_x = lx_lo[k] - lx_hi[k], ln_u = lu_lo[k] - lu_hi[k],
                          ln_g = lg_lo[k] - lg_hi[k];
    qp.q[k] = -(qp.Q[k] * x[k] + qp.S[k].transpose() * u[k] - ln_x - qp.C[k].transpose() * ln_g);
    qp.r[k] = -(qp.R[k] * u[k] + qp.S[k] * x[k] - ln_u - qp.D[k].transpose() * ln_g);
    if (k < N) {
      qp.q[k] -= qp.A[k].transpose() * pi[k];
      qp.r[k] -= qp.B[k].transpose() * pi[k];
    }
    if (k > 0) qp.q[k] += pi[k - 1];
  }
  return c;
}

// Largest deviation of sol from the constructed point: primal (x, u, ξ) and dual (π, λ).
inline void ConstructedError(const ConstructedKkt& c, const RiccatiQpSolution& sol, double* primal,
                             double* dual) {
  *primal = *dual = 0;
  auto dev = [](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    return a.size() ? (a - b).lpNorm<Eigen::Infinity>() : 0.0;
  };
  for (int k = 0; k <= c.qp.horizon; ++k) {
    *primal = std::max(
        {*primal, dev(sol.x[k], c.x[k]), dev(sol.u[k], c.u[k]), dev(sol.slack[k], c.xi[k])});
    if (k < c.qp.horizon) *dual = std::max(*dual, dev(sol.pi[k], c.pi[k]));
    *dual = std::max({*dual, dev(sol.lam_x_lo[k], c.lx_lo[k]), dev(sol.lam_x_hi[k], c.lx_hi[k]),
                      dev(sol.lam_u_lo[k], c.lu_lo[k]), dev(sol.lam_u_hi[k], c.lu_hi[k]),
                      dev(sol.lam_g_lo[k], c.lg_lo[k]), dev(sol.lam_g_hi[k], c.lg_hi[k])});
  }
}

// 1-D: x_1 = x_0 + u, x_0 = 0, |u| ≤ 1, cost ½u² and a row x_1 ≥ 1.5.
inline StageQp OneDimensional(bool soft_row) {
  StageQp qp;
  qp.Resize({1, 1}, {1, 0}, {0, 1});
  qp.A[0].setOnes();
  qp.B[0].setOnes();
  qp.x_lo[0].setZero();
  qp.x_hi[0].setZero();
  qp.R[0].setOnes();
  qp.u_lo[0].setConstant(-1);
  qp.u_hi[0].setConstant(1);
  qp.C[1].setOnes();
  qp.g_lo[1].setConstant(1.5);
  if (soft_row) {
    qp.soft_quadratic[1].setConstant(10);
    qp.soft_linear[1].setConstant(1);
  }
  return qp;
}

// MPC-like: stable dynamics (‖A‖₂ = 0.95), x_0 fixed, |u| ≤ 0.5, hard bounds |x_i| ≤ 1.5 on
// three states, half the rows soft with likely violations, half hard and loose.
inline StageQp TargetProblem(int N, int nx, int nu, int ng, unsigned seed) {
  Rng rng(seed);
  std::vector<int> vx(N + 1, nx), vu(N + 1, nu), vg(N + 1, ng);
  vu[N] = 0;
  StageQp qp = RandomDynamics(rng, vx, vu, vg);
  for (int k = 0; k <= N; ++k) {
    if (k < N) qp.A[k] *= 0.95 / qp.A[k].operatorNorm();
    qp.u_lo[k].setConstant(-0.5);
    qp.u_hi[k].setConstant(0.5);
    qp.x_lo[k].head(3).setConstant(-1.5);
    qp.x_hi[k].head(3).setConstant(1.5);
    for (int j = 0; j < ng; ++j) {
      qp.g_lo[k][j] = -2;
      qp.g_hi[k][j] = 2;
      if (j % 2 == 0) {
        qp.g_hi[k][j] = rng.Uniform(-0.2, 0.5);
        qp.soft_quadratic[k][j] = rng.Uniform(1, 10);
        qp.soft_linear[k][j] = rng.Uniform(0, 0.5);
      }
    }
  }
  qp.x_lo[0] = qp.x_hi[0] = rng.Normal(nx, 1) * 0.3;
  return qp;
}

}  // namespace softmpc::qp_fixtures
