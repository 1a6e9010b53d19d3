// Riccati interior-point QP: against a dense KKT solve on the active set it reports, against
// problems with a constructed KKT point, the unconstrained LQ answer, infeasibility (hard) vs
// the analytic soft slack, the iteration cap, warm start, equality rows, zero allocations in a
// repeated Solve and a NaN datum. Timings are printed, not asserted.
#include "optimal_control/riccati_qp.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <ctime>
#include <iostream>
#include <limits>
#include <random>

#include "tests/common/allocation_counter.h"

namespace softmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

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
bool AllFiniteStages(const std::vector<Eigen::VectorXd>& v) {
  for (const auto& e : v)
    if (!e.allFinite()) return false;
  return true;
}

StageQp RandomDynamics(Rng& rng, const std::vector<int>& nx, const std::vector<int>& nu,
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
void RandomSizes(Rng& rng, int N, std::vector<int>* nx, std::vector<int>* nu,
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
  double strictness = 1e300, rcond = 0;  // min over sides of max(λ, slack): ~0 means a degenerate row
  int active = 0, inactive = 0, soft_violated = 0;
  bool full_rank = false;
};

// With compare, the active set is still sol's but compare's values are checked against the
// dense solution (e.g. a polished point, which may have λ = slack = 0 sides, against the active
// set of a tight IPM solve).
DenseCheck CheckAgainstDenseKkt(const StageQp& qp, const RiccatiQpSolution& sol,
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
      const double a = g.head(off[N] + qp.nx[N] + qp.nu[N]).dot(y.head(off[N] + qp.nx[N] +
                                                                      qp.nu[N]));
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
  out.dual_error = std::max(out.dual_error, (z.tail(m) - nu_ipm).lpNorm<Eigen::Infinity>()) /
                   out.scale;
  return out;
}

// Random bounds and rows around the unconstrained optimum scale: some active, some not.
void AddRandomConstraints(Rng& rng, StageQp* qp, bool with_soft) {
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

// The iterate at duality measure μ is O(μ / min(λ, s)) away from the exact solution; the
// comparisons at 1e-8 need μ well below that.
RiccatiQpOptions Tight() {
  RiccatiQpOptions o;
  o.tolerance = 1e-12;
  return o;
}

TEST(RiccatiQpTest, MatchesDenseKktOnReportedActiveSet) {
  int active = 0, inactive = 0, soft_violated = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(3, 10);
    std::vector<int> nx, nu, ng;
    RandomSizes(rng, N, &nx, &nu, &ng);
    StageQp qp = RandomDynamics(rng, nx, nu, ng);
    AddRandomConstraints(rng, &qp, true);
    RiccatiQpSolver solver(Tight());
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved) << "seed " << seed;
    const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
    ASSERT_TRUE(c.full_rank) << "seed " << seed;
    EXPECT_LT(c.primal_error, 1e-8) << "seed " << seed << " strictness " << c.strictness
                                    << " rcond " << c.rcond;
    EXPECT_LT(c.dual_error, 1e-8) << "seed " << seed;
    active += c.active, inactive += c.inactive, soft_violated += c.soft_violated;
  }
  // The seeds exercise all three kinds of rows.
  EXPECT_GT(active, 20);
  EXPECT_GT(inactive, 20);
  EXPECT_GT(soft_violated, 5);
}

// The same comparison at the default tolerance with the polish, on more seeds and at 1e-10: the
// polished point against the dense solution on the active set of a tight unpolished solve (a
// polished point may have sides with λ = slack = 0, which the λ > slack rule cannot place).
// A rejected polish (a near-degenerate row whose guess fails the checks) is allowed on a few
// seeds; its result must then be the IPM's.
TEST(RiccatiQpTest, PolishedMatchesDenseKktOnMoreSeeds) {
  int polished = 0;
  double worst = 0;
  for (unsigned seed = 1; seed <= 40; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(3, 10);
    std::vector<int> nx, nu, ng;
    RandomSizes(rng, N, &nx, &nu, &ng);
    StageQp qp = RandomDynamics(rng, nx, nu, ng);
    AddRandomConstraints(rng, &qp, true);
    RiccatiQpSolver solver;  // default tolerance 1e-9, polish on
    RiccatiQpSolution sol, tight;
    ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved) << "seed " << seed;
    RiccatiQpOptions o = Tight();
    o.polish = false;
    RiccatiQpSolver ipm(o);
    ASSERT_EQ(ipm.Solve(qp, &tight), QpStatus::kSolved) << "seed " << seed;
    const DenseCheck reference = CheckAgainstDenseKkt(qp, tight);
    ASSERT_TRUE(reference.full_rank) << "seed " << seed;
    if (!sol.polished) {
      std::cout << "seed " << seed << ": polish rejected (strictness " << reference.strictness
                << ")\n";
      continue;
    }
    ++polished;
    const DenseCheck c = CheckAgainstDenseKkt(qp, tight, &sol);
    EXPECT_LT(c.primal_error, 1e-10) << "seed " << seed << " strictness " << c.strictness;
    EXPECT_LT(sol.res_stationarity, 1e-12) << "seed " << seed;
    EXPECT_LT(sol.res_inequality, 1e-12) << "seed " << seed;
    EXPECT_LT(sol.mu, 1e-14) << "seed " << seed;
    EXPECT_LT(c.dual_error, 1e-10) << "seed " << seed;
    worst = std::max({worst, c.primal_error, c.dual_error});
  }
  std::cout << "dense KKT, 40 seeds, tolerance 1e-9: " << polished << " polished, worst error "
            << worst << "\n";
  EXPECT_GE(polished, 36);
}

// A KKT point chosen first: x*, u* on the dynamics, one active side per stage (bound, row or a
// soft row, violated or just touching), π*, λ* > 0; then q, r are set so stationarity holds.
// With degenerate, every stage also gets an x bound exactly at x* with a zero multiplier (weakly
// active: the IPM ends with λ ≈ s ≈ √μ there, so the active-set guess can go either way).
struct ConstructedKkt {
  StageQp qp;
  std::vector<Eigen::VectorXd> x, u, pi, lx_lo, lx_hi, lu_lo, lu_hi, lg_lo, lg_hi, xi;
};

ConstructedKkt MakeConstructedKkt(unsigned seed, bool degenerate = false) {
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
void ConstructedError(const ConstructedKkt& c, const RiccatiQpSolution& sol, double* primal,
                      double* dual) {
  *primal = *dual = 0;
  auto dev = [](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    return a.size() ? (a - b).lpNorm<Eigen::Infinity>() : 0.0;
  };
  for (int k = 0; k <= c.qp.horizon; ++k) {
    *primal = std::max({*primal, dev(sol.x[k], c.x[k]), dev(sol.u[k], c.u[k]),
                        dev(sol.slack[k], c.xi[k])});
    if (k < c.qp.horizon) *dual = std::max(*dual, dev(sol.pi[k], c.pi[k]));
    *dual = std::max({*dual, dev(sol.lam_x_lo[k], c.lx_lo[k]), dev(sol.lam_x_hi[k], c.lx_hi[k]),
                      dev(sol.lam_u_lo[k], c.lu_lo[k]), dev(sol.lam_u_hi[k], c.lu_hi[k]),
                      dev(sol.lam_g_lo[k], c.lg_lo[k]), dev(sol.lam_g_hi[k], c.lg_hi[k])});
  }
}

TEST(RiccatiQpTest, RecoversConstructedKktPoint) {
  for (unsigned seed = 20; seed < 30; ++seed) {
    const ConstructedKkt c = MakeConstructedKkt(seed);
    RiccatiQpOptions o = Tight();
    o.polish = false;  // the IPM's own accuracy
    RiccatiQpSolver solver(o);
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(c.qp, &sol), QpStatus::kSolved) << "seed " << seed;
    EXPECT_FALSE(sol.polished);
    double primal, dual;
    ConstructedError(c, sol, &primal, &dual);
    EXPECT_LT(primal, 1e-8) << seed;
    EXPECT_LT(dual, 1e-8) << seed;
  }
}

// The polish at the default tolerance (1e-9, μ ~ 1e-9): the IPM alone is ~1e-7 off; the
// polished point is the exact solution up to rounding.
TEST(RiccatiQpTest, PolishRecoversConstructedKktPointExactly) {
  double worst_ipm = 0, worst_polished = 0;
  for (unsigned seed = 20; seed < 40; ++seed) {
    const ConstructedKkt c = MakeConstructedKkt(seed);
    RiccatiQpOptions o;
    o.polish = false;
    RiccatiQpSolver ipm(o);
    RiccatiQpSolver polished;  // defaults: polish on
    RiccatiQpSolution a, b;
    ASSERT_EQ(ipm.Solve(c.qp, &a), QpStatus::kSolved) << seed;
    ASSERT_EQ(polished.Solve(c.qp, &b), QpStatus::kSolved) << seed;
    EXPECT_TRUE(b.polished) << seed;
    EXPECT_EQ(b.iterations, a.iterations);
    double primal, dual;
    ConstructedError(c, a, &primal, &dual);
    worst_ipm = std::max({worst_ipm, primal, dual});
    ConstructedError(c, b, &primal, &dual);
    worst_polished = std::max({worst_polished, primal, dual});
    EXPECT_LT(primal, 1e-11) << seed;
    EXPECT_LT(dual, 1e-11) << seed;
    EXPECT_LT(b.res_stationarity, 1e-12) << seed;
    EXPECT_LT(b.res_equality, 1e-12) << seed;
    EXPECT_LT(b.res_inequality, 1e-12) << seed;
    EXPECT_LT(b.mu, 1e-14) << seed;
    EXPECT_LE(b.objective, a.objective + 1e-12 * std::max(1.0, std::abs(a.objective))) << seed;
  }
  std::cout << "constructed KKT points, tolerance 1e-9: IPM error " << worst_ipm
            << ", polished " << worst_polished << "\n";
}

// A weakly active bound (active, multiplier 0) on every stage: whichever way the guess goes
// (active with λ ≈ 0, or inactive with slack ≈ 0), the result must be the constructed point;
// an accepted polish to rounding, a rejected one to the IPM's accuracy (O(√μ) on such rows).
TEST(RiccatiQpTest, PolishIsSafeOnDegenerateActiveSet) {
  int accepted = 0;
  for (unsigned seed = 20; seed < 40; ++seed) {
    const ConstructedKkt c = MakeConstructedKkt(seed, true);
    RiccatiQpSolver solver;
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(c.qp, &sol), QpStatus::kSolved) << seed;
    double primal, dual;
    ConstructedError(c, sol, &primal, &dual);
    // Multipliers need not be unique here (the IPM's differ from the constructed ones by up to
    // ~1e-2), so the duals are checked through the residuals of the polished point.
    EXPECT_LT(primal, sol.polished ? 1e-10 : 1e-3) << seed << " polished " << sol.polished;
    if (sol.polished) {
      EXPECT_LT(sol.res_stationarity, 1e-12) << seed;
      EXPECT_LT(sol.res_inequality, 1e-12) << seed;
      EXPECT_LT(sol.mu, 1e-14) << seed;
    }
    accepted += sol.polished;
  }
  std::cout << "degenerate: polish accepted on " << accepted << " of 20\n";
  EXPECT_GT(accepted, 10);
}

// A loose tolerance leaves a poor active-set guess: the polish must then be rejected (the
// result bit-equal to the unpolished IPM's) or, when accepted, be the exact solution.
TEST(RiccatiQpTest, PolishFromLooseIterateIsExactOrRejected) {
  int accepted = 0, rejected = 0;
  for (unsigned seed = 1; seed <= 40; ++seed) {
    for (bool degenerate : {false, true}) {
      const ConstructedKkt c = MakeConstructedKkt(seed + 100, degenerate);
      RiccatiQpOptions o;
      o.tolerance = 1e-2;
      o.polish = false;
      RiccatiQpSolver ipm(o);
      o.polish = true;
      RiccatiQpSolver polished(o);
      RiccatiQpSolution a, b;
      ASSERT_EQ(ipm.Solve(c.qp, &a), QpStatus::kSolved) << seed;
      ASSERT_EQ(polished.Solve(c.qp, &b), QpStatus::kSolved) << seed;
      if (b.polished) {
        ++accepted;
        double primal, dual;
        ConstructedError(c, b, &primal, &dual);
        EXPECT_LT(primal, 1e-10) << seed << " degenerate " << degenerate;
        if (!degenerate) {
          EXPECT_LT(dual, 1e-10) << seed;  // unique multipliers
        }
        EXPECT_LT(b.res_stationarity, 1e-10) << seed;
      } else {
        ++rejected;
        for (int k = 0; k <= c.qp.horizon; ++k) {
          EXPECT_EQ(a.x[k], b.x[k]) << seed;
          EXPECT_EQ(a.u[k], b.u[k]) << seed;
          EXPECT_EQ(a.lam_g_lo[k], b.lam_g_lo[k]) << seed;
          EXPECT_EQ(a.slack[k], b.slack[k]) << seed;
        }
        EXPECT_EQ(a.objective, b.objective);
        EXPECT_EQ(a.mu, b.mu);
      }
    }
  }
  std::cout << "tolerance 1e-2: polish accepted " << accepted << ", rejected " << rejected
            << "\n";
  EXPECT_GT(rejected, 0);  // the rejection path is exercised
}

TEST(RiccatiQpTest, UnconstrainedEqualsDenseLq) {
  for (unsigned seed = 40; seed < 44; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(3, 10);
    std::vector<int> nx, nu, ng;
    RandomSizes(rng, N, &nx, &nu, &ng);
    StageQp qp = RandomDynamics(rng, nx, nu, ng);  // rows present but with no sides
    for (bool fixed_x0 : {false, true}) {
      if (fixed_x0) qp.x_lo[0] = qp.x_hi[0] = rng.Normal(nx[0], 1);
      RiccatiQpSolver solver(Tight());
      RiccatiQpSolution sol;
      ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
      if (!fixed_x0) {
        EXPECT_EQ(sol.iterations, 1);  // one Newton step on an LQ problem
      }
      const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
      ASSERT_TRUE(c.full_rank);
      EXPECT_EQ(c.active, fixed_x0 ? nx[0] : 0);
      EXPECT_LT(c.primal_error, 1e-9) << seed;
      EXPECT_LT(c.dual_error, 1e-9) << seed;
    }
  }
}

// Fixed components (lo = hi) are equalities solved exactly with their own multipliers, not two
// barrier sides: an LQ problem with x_0, half of x_N and one input of the middle stage fixed is
// still one Newton step, and the dense KKT solve of the same equalities agrees.
TEST(RiccatiQpTest, FixedComponentsAreExactEqualities) {
  for (unsigned seed = 50; seed < 56; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(3, 10);
    std::vector<int> nx, nu, ng;
    RandomSizes(rng, N, &nx, &nu, &ng);
    StageQp qp = RandomDynamics(rng, nx, nu, ng);  // rows present but with no sides
    qp.x_lo[0] = qp.x_hi[0] = rng.Normal(nx[0], 1);
    const int half = std::max(1, nx[N] / 2);
    qp.x_lo[N].head(half) = qp.x_hi[N].head(half) = rng.Normal(half, 1);
    const int mid = N / 2;
    if (nu[mid] > 0) qp.u_lo[mid][0] = qp.u_hi[mid][0] = 0.3;
    RiccatiQpSolver solver(Tight());
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved) << seed;
    EXPECT_EQ(sol.iterations, 1) << seed;
    EXPECT_LT((sol.x[N].head(half) - qp.x_lo[N].head(half)).lpNorm<Eigen::Infinity>(), 1e-12);
    const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
    ASSERT_TRUE(c.full_rank) << seed;
    EXPECT_EQ(c.active, nx[0] + half + (nu[mid] > 0 ? 1 : 0)) << seed;
    EXPECT_LT(c.primal_error, 1e-9) << seed;
    EXPECT_LT(c.dual_error, 1e-9) << seed;
  }
}

// 1-D: x_1 = x_0 + u, x_0 = 0, |u| ≤ 1, cost ½u² and a row x_1 ≥ 1.5.
StageQp OneDimensional(bool soft_row) {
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

TEST(RiccatiQpTest, InfeasibleHardAndAnalyticSoftSlack) {
  RiccatiQpSolver solver;
  RiccatiQpSolution sol;
  EXPECT_EQ(solver.Solve(OneDimensional(false), &sol), QpStatus::kInfeasible);
  // The same bound as an x bound on x_1.
  StageQp xb = OneDimensional(false);
  xb.g_lo[1].setConstant(-kInf);
  xb.x_lo[1].setConstant(1.5);
  EXPECT_EQ(solver.Solve(xb, &sol), QpStatus::kInfeasible);
  // A random problem whose x_N bound is beyond what the input bounds can reach.
  Rng rng(7);
  std::vector<int> nx, nu, ng;
  RandomSizes(rng, 5, &nx, &nu, &ng);
  StageQp big = RandomDynamics(rng, nx, nu, ng);
  AddRandomConstraints(rng, &big, false);
  big.x_lo[0] = big.x_hi[0] = Eigen::VectorXd::Zero(nx[0]);
  big.x_lo[5][0] = 1e3;
  EXPECT_EQ(solver.Solve(big, &sol), QpStatus::kInfeasible) << sol.iterations;
  // Soft: min ½u² + ½·10ξ² + ξ with ξ = 1.5 − u: the unconstrained u = 16/11 > 1, so u = 1,
  // ξ = 0.5, λ_g = 10·0.5 + 1 = 6 and λ_u,hi = 6 − 1 = 5.
  solver.mutable_options().tolerance = 1e-11;
  ASSERT_EQ(solver.Solve(OneDimensional(true), &sol), QpStatus::kSolved);
  EXPECT_NEAR(sol.u[0][0], 1, 1e-9);
  EXPECT_NEAR(sol.slack[1][0], 0.5, 1e-9);
  EXPECT_NEAR(sol.lam_g_lo[1][0], 6, 1e-9);
  EXPECT_NEAR(sol.lam_u_hi[0][0], 5, 1e-9);
  EXPECT_NEAR(sol.objective, 0.5 + 0.5 * 10 * 0.25 + 0.5, 1e-9);
}

// MPC-like: stable dynamics (‖A‖₂ = 0.95), x_0 fixed, |u| ≤ 0.5, hard bounds |x_i| ≤ 1.5 on
// three states, half the rows soft with likely violations, half hard and loose.
StageQp TargetProblem(int N, int nx, int nu, int ng, unsigned seed) {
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

TEST(RiccatiQpTest, RespectsIterationCap) {
  const StageQp qp = TargetProblem(7, 8, 4, 4, 3);
  RiccatiQpOptions o;
  o.max_iterations = 2;
  RiccatiQpSolver solver(o);
  RiccatiQpSolution sol;
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kIterationLimit);
  EXPECT_EQ(sol.iterations, 2);
  solver.mutable_options().max_iterations = 50;
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  EXPECT_GT(sol.iterations, 2);
}

// The wall-clock budget (solver.max_wall_time_s for rti / sqp): a budget no iteration fits in
// ends the solve at its first check, capped, with an iterate; an ample one changes nothing.
TEST(RiccatiQpTest, RespectsWallTimeCap) {
  const StageQp qp = TargetProblem(7, 8, 4, 4, 3);
  RiccatiQpOptions o;
  o.max_wall_time_s = 1e-12;
  RiccatiQpSolver solver(o);
  RiccatiQpSolution sol;
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kIterationLimit);
  EXPECT_EQ(sol.iterations, 0);
  EXPECT_TRUE(AllFiniteStages(sol.x) && AllFiniteStages(sol.u));
  solver.mutable_options().max_wall_time_s = 3600;
  RiccatiQpSolution ample;
  EXPECT_EQ(solver.Solve(qp, &ample), QpStatus::kSolved);
  RiccatiQpSolver uncapped{RiccatiQpOptions{}};
  RiccatiQpSolution free;
  ASSERT_EQ(uncapped.Solve(qp, &free), QpStatus::kSolved);
  EXPECT_EQ(ample.iterations, free.iterations);
  EXPECT_EQ(ample.objective, free.objective);
  o.max_wall_time_s = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
}

TEST(RiccatiQpTest, WarmStartSameAnswerNoMoreIterations) {
  for (unsigned seed : {4u, 5u, 6u}) {
    const StageQp qp = TargetProblem(10, 8, 4, 4, seed);
    RiccatiQpOptions o = Tight();
    o.warm_start = false;
    RiccatiQpSolver cold(o);
    RiccatiQpSolution cold_sol, warm_sol;
    ASSERT_EQ(cold.Solve(qp, &cold_sol), QpStatus::kSolved);
    warm_sol = cold_sol;
    RiccatiQpSolver warm(Tight());
    ASSERT_EQ(warm.Solve(qp, &warm_sol), QpStatus::kSolved);
    EXPECT_LE(warm_sol.iterations, cold_sol.iterations);
    std::cout << "warm start: " << warm_sol.iterations << " iterations, cold "
              << cold_sol.iterations << "\n";
    for (int k = 0; k <= qp.horizon; ++k)
      EXPECT_LT((warm_sol.u[k] - cold_sol.u[k]).lpNorm<Eigen::Infinity>(), 1e-8);
    EXPECT_NEAR(warm_sol.objective, cold_sol.objective, 1e-9 * std::abs(cold_sol.objective));
  }
}

TEST(RiccatiQpTest, EqualityBoundsAndRowsAreMet) {
  StageQp qp = TargetProblem(8, 6, 3, 2, 9);
  const Eigen::VectorXd target = Eigen::VectorXd::LinSpaced(6, -0.2, 0.3);
  qp.x_lo[8] = qp.x_hi[8] = target;
  for (int k = 0; k <= 8; ++k) {  // the rows hard, row 0 of stage 3 an equality
    qp.soft_quadratic[k].setZero();
    qp.soft_linear[k].setZero();
    qp.g_lo[k].setConstant(-kInf);
    qp.g_hi[k].setConstant(kInf);
  }
  qp.g_lo[3][0] = qp.g_hi[3][0] = 0.05;
  for (int k = 0; k < 8; ++k) {  // inputs loose enough to reach the target
    qp.u_lo[k].setConstant(-10);
    qp.u_hi[k].setConstant(10);
  }
  RiccatiQpSolver solver;  // default tolerance 1e-9
  RiccatiQpSolution sol;
  ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  std::cout << "equality rows: " << sol.iterations << " iterations\n";
  EXPECT_LT((sol.x[8] - target).lpNorm<Eigen::Infinity>(), 1e-8);
  EXPECT_NEAR((qp.C[3].row(0) * sol.x[3] + qp.D[3].row(0) * sol.u[3]).value(), 0.05, 1e-8);
  EXPECT_LT((sol.x[0] - qp.x_lo[0]).lpNorm<Eigen::Infinity>(), 1e-8);
  solver.mutable_options() = Tight();
  ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
  ASSERT_TRUE(c.full_rank);
  EXPECT_LT(c.primal_error, 1e-8) << c.strictness;
}

TEST(RiccatiQpTest, SecondSolveDoesNotAllocateAndNaNFails) {
  StageQp qp = TargetProblem(7, 16, 4, 6, 11);
  RiccatiQpSolver solver;
  RiccatiQpSolution sol;
  ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  qp.q[3] *= 1.1;  // new data, same sizes; warm start on (default)
  qp.x_lo[0] = qp.x_hi[0] = qp.x_lo[0] * 0.9;
  const long before = testing::AllocationCount();
  const QpStatus status = solver.Solve(qp, &sol);
  const long allocations = testing::AllocationCount() - before;
  EXPECT_EQ(status, QpStatus::kSolved);
  EXPECT_EQ(allocations, 0);
  // Nor does a solve whose polish is accepted (the one above may be rejected).
  const ConstructedKkt c = MakeConstructedKkt(21);
  RiccatiQpSolver polishing;
  RiccatiQpSolution psol;
  ASSERT_EQ(polishing.Solve(c.qp, &psol), QpStatus::kSolved);
  const long before_polish = testing::AllocationCount();
  ASSERT_EQ(polishing.Solve(c.qp, &psol), QpStatus::kSolved);
  EXPECT_EQ(testing::AllocationCount() - before_polish, 0);
  EXPECT_TRUE(psol.polished);
  // The counter does count Eigen allocations.
  const long probe = testing::AllocationCount();
  Eigen::VectorXd fresh(64);
  fresh.setZero();
  EXPECT_GT(testing::AllocationCount(), probe);

  qp.q[2][1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kNumericalFailure);
  qp.q[2][1] = 0;
  qp.A[1](0, 0) = kInf;
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kNumericalFailure);
}

TEST(RiccatiQpTest, PrintsTiming) {
  for (int N : {7, 50}) {
    for (bool polish : {false, true}) {
      StageQp qp = TargetProblem(N, 16, 4, 6, 13);
      RiccatiQpOptions o;
      o.warm_start = false;
      o.polish = polish;
      RiccatiQpSolver solver(o);
      RiccatiQpSolution sol;
      ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
      const int reps = N == 7 ? 200 : 40;
      // Process CPU time, less disturbed than wall time on a shared machine.
      const std::clock_t t0 = std::clock();
      for (int i = 0; i < reps; ++i) solver.Solve(qp, &sol);
      const double us = 1e6 * static_cast<double>(std::clock() - t0) / CLOCKS_PER_SEC / reps;
      std::cout << "N=" << N << " nx=16 nu=4 ng=6, polish " << polish << " (polished "
                << sol.polished << "): " << sol.iterations << " iterations, " << us
                << " us CPU/solve (cold)\n";
    }
  }
}

}  // namespace
}  // namespace softmpc
