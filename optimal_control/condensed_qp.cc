#include "optimal_control/condensed_qp.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace softmpc {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// A constraint whose normal, in the metric of H⁻¹, has a component orthogonal to the working
// set below this fraction of its length counts as linearly dependent on it.
constexpr double kDependent = 1e-10;

double InfNorm(const Eigen::VectorXd& v) { return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0; }

bool AllFinite(const std::vector<Eigen::MatrixXd>& v) {
  for (const auto& m : v)
    if (!m.allFinite()) return false;
  return true;
}
bool AllFinite(const std::vector<Eigen::VectorXd>& v) {
  for (const auto& m : v)
    if (!m.allFinite()) return false;
  return true;
}
bool NoNaN(const std::vector<Eigen::VectorXd>& v) {
  for (const auto& m : v)
    if (m.array().isNaN().any()) return false;
  return true;
}

bool IsSoft(const StageQp& qp, int k, int j) {
  return (qp.soft_quadratic[k][j] > 0 || qp.soft_linear[k][j] > 0) &&
         (qp.g_lo[k][j] > -kInf || qp.g_hi[k][j] < kInf);
}

bool IsFixed(double lo, double hi) { return lo == hi && std::isfinite(lo); }

}  // namespace

bool CondensedQpOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (max_iterations < 0) return fail("max_iterations must be ≥ 0");
  if (!(feasibility_tolerance > 0)) return fail("feasibility_tolerance must be > 0");
  if (!(regularization >= 0)) return fail("regularization must be ≥ 0");
  if (!(soft_regularization > 0)) return fail("soft_regularization must be > 0");
  return true;
}

// Constraint rows: index i < mg is general row i of G (a bound of x_k, k ≥ 1, or a general row
// C_k x_k + D_k u_k); i ≥ mg is the simple bound of variable i − mg. A side is the constraint
// nᵀv ≥ b with n = σ·row (+ e_ξ on a soft row), σ = +1 and b = lo for the lower side, σ = −1 and
// b = −hi for the upper one; a constraint id is 2 i + side (side 0 lower, 1 upper).
struct CondensedQpSolver::Workspace {
  // Sizes and pattern.
  std::vector<int> nx, nu, ng;
  std::vector<char> x0_fixed;                        // per component of x_0
  std::vector<std::vector<char>> soft;               // per stage and general row
  int N = 0, nv = 0, n0f = 0, mg = 0, num_rows = 0;  // num_rows = mg + nv
  std::vector<int> x0_var;                           // variable of a free x_0 component, or −1
  std::vector<int> var_kind, var_stage, var_comp;    // per variable: 0 x_0, 1 u, 2 ξ; where
  std::vector<int> u_off, col_end;               // u_k's first variable; Φ_k's non-zero columns
  std::vector<std::vector<int>> xrow;            // G row of x_k component i (k ≥ 1)
  std::vector<std::vector<int>> grow;            // G row of general row j of stage k
  std::vector<std::vector<int>> xi_var;          // slack variable of soft row (k, j), or −1
  std::vector<int> row_stage, row_comp, row_xi;  // per G row: stage, component / row, ξ or −1
  std::vector<char> row_is_x;                    // G row is an x bound (else a general row)
  // Condensing.
  std::vector<Eigen::MatrixXd> Phi;  // nx_k × nv
  std::vector<Eigen::VectorXd> c;    // nx_k
  Eigen::MatrixXd QPhi, SPhi, CPhi;
  Eigen::VectorXd tmp_x, tmp_u;
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> G;  // mg × nv
  Eigen::VectorXd lo, hi;           // num_rows: the rows' and bounds' bounds (±∞ absent)
  std::vector<char> is_eq, active;  // per row: an equality; per side id: in the working set
  // (both sides of an equality; both sides of a soft row with lo > hi may be active)
  std::vector<int> used;  // G rows with a finite side
  // Goldfarb–Idnani.
  Eigen::LLT<Eigen::MatrixXd> llt;
  Eigen::MatrixXd J, R;
  Eigen::VectorXd v, v_unc, d, z, r, lam, w, a;
  std::vector<int> act;  // working set (ids), first q entries
  int q = 0;
  std::vector<int> warm;  // previous solve's active inequality ids
  int warm_count = 0;
  bool warm_valid = false;
  int iterations = 0;
  // Output helpers.
  std::vector<Eigen::VectorXd> ln_x, ln_u, ln_g, lam_xi;  // net multipliers per stage
  std::vector<Eigen::VectorXd> rx, ru;

  bool SamePattern(const StageQp& qp) const;
  void Size(const StageQp& qp);
  void Condense(const StageQp& qp);
  bool Factor(double regularization);
  // Constraint geometry.
  double RowValue(int i) const;    // row_i · v (without ξ)
  double SideValue(int id) const;  // nᵀv − b of the side
  void SideNormalInJ(int id);      // d = Jᵀ n
  bool AddToFactor(int id);        // false: dependent on the working set
  void DropFromFactor(int k);
  void SolveEqp();  // v, lam of the working set's equality QP
  QpStatus Run(const CondensedQpOptions& o, bool use_warm);
  void Output(const StageQp& qp, RiccatiQpSolution* s);
};

bool CondensedQpSolver::Workspace::SamePattern(const StageQp& qp) const {
  if (qp.nx != nx || qp.nu != nu || qp.ng != ng) return false;
  for (int i = 0; i < qp.nx[0]; ++i)
    if (x0_fixed[i] != IsFixed(qp.x_lo[0][i], qp.x_hi[0][i])) return false;
  for (int k = 0; k <= qp.horizon; ++k)
    for (int j = 0; j < qp.ng[k]; ++j)
      if (soft[k][j] != IsSoft(qp, k, j)) return false;
  return true;
}

void CondensedQpSolver::Workspace::Size(const StageQp& qp) {
  nx = qp.nx, nu = qp.nu, ng = qp.ng;
  N = qp.horizon;
  x0_fixed.assign(nx[0], 0);
  x0_var.assign(nx[0], -1);
  n0f = 0;
  for (int i = 0; i < nx[0]; ++i) {
    x0_fixed[i] = IsFixed(qp.x_lo[0][i], qp.x_hi[0][i]);
    if (!x0_fixed[i]) x0_var[i] = n0f++;
  }
  u_off.assign(N + 1, 0), col_end.assign(N + 1, 0);
  int off = n0f;
  for (int k = 0; k <= N; ++k) {
    col_end[k] = off;  // Φ_k depends on x_0,free and u_0..u_{k−1}
    u_off[k] = off;
    off += nu[k];
  }
  soft.assign(N + 1, {});
  xi_var.assign(N + 1, {});
  for (int k = 0; k <= N; ++k) {
    soft[k].assign(ng[k], 0);
    xi_var[k].assign(ng[k], -1);
    for (int j = 0; j < ng[k]; ++j) {
      soft[k][j] = IsSoft(qp, k, j);
      if (soft[k][j]) xi_var[k][j] = off++;
    }
  }
  nv = off;
  var_kind.assign(nv, 0), var_stage.assign(nv, 0), var_comp.assign(nv, 0);
  for (int i = 0; i < nx[0]; ++i)
    if (x0_var[i] >= 0) var_kind[x0_var[i]] = 0, var_comp[x0_var[i]] = i;
  for (int k = 0; k <= N; ++k) {
    for (int i = 0; i < nu[k]; ++i)
      var_kind[u_off[k] + i] = 1, var_stage[u_off[k] + i] = k, var_comp[u_off[k] + i] = i;
    for (int j = 0; j < ng[k]; ++j)
      if (xi_var[k][j] >= 0)
        var_kind[xi_var[k][j]] = 2, var_stage[xi_var[k][j]] = k, var_comp[xi_var[k][j]] = j;
  }
  // Every x_k component (k ≥ 1) and every general row has a G row, bounded or not (stable ids).
  xrow.assign(N + 1, {});
  grow.assign(N + 1, {});
  row_stage.clear(), row_comp.clear(), row_xi.clear(), row_is_x.clear();
  for (int k = 0; k <= N; ++k) {
    if (k > 0) {
      xrow[k].resize(nx[k]);
      for (int i = 0; i < nx[k]; ++i) {
        xrow[k][i] = static_cast<int>(row_stage.size());
        row_stage.push_back(k), row_comp.push_back(i), row_xi.push_back(-1);
        row_is_x.push_back(1);
      }
    }
    grow[k].resize(ng[k]);
    for (int j = 0; j < ng[k]; ++j) {
      grow[k][j] = static_cast<int>(row_stage.size());
      row_stage.push_back(k), row_comp.push_back(j), row_xi.push_back(xi_var[k][j]);
      row_is_x.push_back(0);
    }
  }
  mg = static_cast<int>(row_stage.size());
  num_rows = mg + nv;
  Phi.resize(N + 1), c.resize(N + 1);
  int nx_max = 0, nu_max = 0, ng_max = 0;
  for (int k = 0; k <= N; ++k) {
    Phi[k].setZero(nx[k], nv);
    c[k].setZero(nx[k]);
    nx_max = std::max(nx_max, nx[k]), nu_max = std::max(nu_max, nu[k]);
    ng_max = std::max(ng_max, ng[k]);
  }
  QPhi.setZero(nx_max, nv), SPhi.setZero(nu_max, nv), CPhi.setZero(ng_max, nv);
  tmp_x.setZero(nx_max), tmp_u.setZero(nu_max);
  H.setZero(nv, nv), g.setZero(nv);
  G.setZero(mg, nv);
  lo.setZero(num_rows), hi.setZero(num_rows);
  is_eq.assign(num_rows, 0), active.assign(2 * num_rows, 0);
  used.clear();
  used.reserve(mg);
  llt = Eigen::LLT<Eigen::MatrixXd>(nv);
  J.setZero(nv, nv), R.setZero(nv, nv);
  for (auto* e : {&v, &v_unc, &d, &z, &r, &lam, &w}) e->setZero(nv);
  a.setZero(mg);
  act.assign(nv, -1);
  warm.assign(nv, -1);
  warm_count = 0, warm_valid = false, q = 0;
  ln_x.resize(N + 1), ln_u.resize(N + 1), ln_g.resize(N + 1), lam_xi.resize(N + 1);
  rx.resize(N + 1), ru.resize(N + 1);
  for (int k = 0; k <= N; ++k) {
    ln_x[k].setZero(nx[k]), ln_u[k].setZero(nu[k]), ln_g[k].setZero(ng[k]);
    lam_xi[k].setZero(ng[k]);
    rx[k].setZero(nx[k]), ru[k].setZero(nu[k]);
  }
}

// Φ_k, c_k by the forward recursion (only Φ_k's first col_end[k] columns are non-zero), then H, g
// stage by stage and the rows with their bounds shifted by the constant part.
void CondensedQpSolver::Workspace::Condense(const StageQp& qp) {
  for (int i = 0; i < nx[0]; ++i) {
    Phi[0].row(i).setZero();
    if (x0_fixed[i]) {
      c[0][i] = qp.x_lo[0][i];
    } else {
      c[0][i] = 0;
      Phi[0](i, x0_var[i]) = 1;
    }
  }
  for (int k = 0; k < N; ++k) {
    const int ce = col_end[k];
    Phi[k + 1].leftCols(ce).noalias() = qp.A[k] * Phi[k].leftCols(ce);
    Phi[k + 1].middleCols(u_off[k], nu[k]) = qp.B[k];
    c[k + 1] = qp.b[k];
    c[k + 1].noalias() += qp.A[k] * c[k];
  }
  H.setZero();
  g.setZero();
  for (int k = 0; k <= N; ++k) {
    const int ce = col_end[k], uo = u_off[k], nk = nx[k], mk = nu[k];
    auto Pk = Phi[k].leftCols(ce);
    auto QP = QPhi.topLeftCorner(nk, ce);
    QP.noalias() = qp.Q[k] * Pk;
    // Only H's lower triangle is formed (the Cholesky factorisation reads no more).
    H.topLeftCorner(ce, ce).triangularView<Eigen::Lower>() += Pk.transpose() * QP;
    if (mk > 0) {
      auto SP = SPhi.topLeftCorner(mk, ce);
      SP.noalias() = qp.S[k] * Pk;
      H.block(uo, 0, mk, ce) += SP;
      H.block(uo, uo, mk, mk) += qp.R[k];
    }
    auto tx = tmp_x.head(nk);
    tx = qp.q[k];
    tx.noalias() += qp.Q[k] * c[k];
    g.head(ce).noalias() += Pk.transpose() * tx;
    if (mk > 0) {
      auto tu = tmp_u.head(mk);
      tu = qp.r[k];
      tu.noalias() += qp.S[k] * c[k];
      g.segment(uo, mk) += tu;
    }
    for (int j = 0; j < ng[k]; ++j) {
      const int xv = xi_var[k][j];
      if (xv < 0) continue;
      H(xv, xv) = std::max(qp.soft_quadratic[k][j], 0.0);
      g[xv] = qp.soft_linear[k][j];
    }
  }
  // Rows and bounds.
  used.clear();
  for (int k = 1; k <= N; ++k)
    for (int i = 0; i < nx[k]; ++i) {
      const int row = xrow[k][i];
      const double l = qp.x_lo[k][i], h = qp.x_hi[k][i];
      lo[row] = l - c[k][i], hi[row] = h - c[k][i];
      is_eq[row] = IsFixed(l, h);
      if (l > -kInf || h < kInf) {
        G.row(row).head(col_end[k]) = Phi[k].row(i).head(col_end[k]);
        used.push_back(row);
      } else {
        lo[row] = -kInf, hi[row] = kInf;
      }
    }
  for (int k = 0; k <= N; ++k) {
    if (ng[k] == 0) continue;
    const int ce = col_end[k];
    auto CP = CPhi.topLeftCorner(ng[k], ce);
    CP.noalias() = qp.C[k] * Phi[k].leftCols(ce);
    for (int j = 0; j < ng[k]; ++j) {
      const int row = grow[k][j];
      const double l = qp.g_lo[k][j], h = qp.g_hi[k][j];
      if (!(l > -kInf || h < kInf)) {
        lo[row] = -kInf, hi[row] = kInf, is_eq[row] = 0;
        continue;
      }
      const double shift = qp.C[k].row(j).dot(c[k]);
      lo[row] = l - shift, hi[row] = h - shift;
      is_eq[row] = IsFixed(l, h) && !soft[k][j];
      G.row(row).head(ce) = CP.row(j);
      G.row(row).segment(u_off[k], nu[k]) = qp.D[k].row(j);
      used.push_back(row);
    }
  }
  for (int i = 0; i < nx[0]; ++i) {
    if (x0_fixed[i]) continue;
    const int row = mg + x0_var[i];
    lo[row] = qp.x_lo[0][i], hi[row] = qp.x_hi[0][i];
    is_eq[row] = 0;
  }
  for (int k = 0; k <= N; ++k) {
    for (int i = 0; i < nu[k]; ++i) {
      const int row = mg + u_off[k] + i;
      lo[row] = qp.u_lo[k][i], hi[row] = qp.u_hi[k][i];
      is_eq[row] = IsFixed(lo[row], hi[row]);
    }
    for (int j = 0; j < ng[k]; ++j) {
      const int xv = xi_var[k][j];
      if (xv < 0) continue;
      lo[mg + xv] = 0, hi[mg + xv] = kInf, is_eq[mg + xv] = 0;
    }
  }
}

// H = L Lᵀ (regularised if needed), J = L⁻ᵀ, the unconstrained minimiser v_unc = −H⁻¹ g.
bool CondensedQpSolver::Workspace::Factor(double regularization) {
  auto well_conditioned = [&]() {
    if (llt.info() != Eigen::Success) return false;
    const auto diag = llt.matrixLLT().diagonal();
    if (diag.size() == 0) return true;
    const double l = diag.minCoeff(), h = diag.maxCoeff();
    return std::isfinite(h) && l > 0 &&
           l * l > 100 * std::numeric_limits<double>::epsilon() * h * h;
  };
  llt.compute(H);
  if (!well_conditioned()) {
    const double shift = regularization * std::max(1.0, H.diagonal().cwiseAbs().maxCoeff());
    H.diagonal().array() += shift;
    llt.compute(H);
    if (llt.info() != Eigen::Success || !llt.matrixLLT().diagonal().allFinite() ||
        (nv > 0 && !(llt.matrixLLT().diagonal().minCoeff() > 0)))
      return false;
  }
  J.setIdentity();
  llt.matrixU().solveInPlace(J);  // (Lᵀ)⁻¹
  d.noalias() = J.transpose() * g;
  v_unc.noalias() = -J * d;
  return v_unc.allFinite();
}

double CondensedQpSolver::Workspace::RowValue(int i) const {
  return i < mg ? G.row(i).dot(v) : v[i - mg];
}

double CondensedQpSolver::Workspace::SideValue(int id) const {
  const int i = id >> 1;
  const bool upper = id & 1;
  const double val = RowValue(i), xi = i < mg && row_xi[i] >= 0 ? v[row_xi[i]] : 0.0;
  return upper ? hi[i] - val + xi : val + xi - lo[i];
}

void CondensedQpSolver::Workspace::SideNormalInJ(int id) {
  const int i = id >> 1;
  const double sigma = (id & 1) ? -1.0 : 1.0;
  if (i < mg) {
    d.noalias() = J.transpose() * G.row(i).transpose();
    if (sigma < 0) d = -d;
    if (row_xi[i] >= 0) d += J.row(row_xi[i]).transpose();
  } else {
    d = sigma * J.row(i - mg).transpose();
  }
}

namespace {
// Givens rotation zeroing b in (a, b): (c a + s b, −s a + c b) = (ρ, 0).
inline void Givens(double a, double b, double* c, double* s, double* rho) {
  if (b == 0) {
    *c = 1, *s = 0, *rho = a;
    return;
  }
  const double h = std::sqrt(a * a + b * b);  // (no over/underflow at these scales)
  *c = a / h, *s = b / h, *rho = h;
}
}  // namespace

// With d = Jᵀ n of the side: rotates d[q+1..] into d[q] (columns of J likewise) and appends the
// column d[0..q] to R.
bool CondensedQpSolver::Workspace::AddToFactor(int id) {
  SideNormalInJ(id);
  const double total = d.norm(), orth = d.tail(nv - q).norm();
  if (!(orth > kDependent * total)) return false;
  for (int j = nv - 1; j > q; --j) {
    double cs, sn, rho;
    Givens(d[j - 1], d[j], &cs, &sn, &rho);
    if (sn == 0) continue;
    d[j - 1] = rho, d[j] = 0;
    for (int i = 0; i < nv; ++i) {
      const double x1 = J(i, j - 1), x2 = J(i, j);
      J(i, j - 1) = cs * x1 + sn * x2;
      J(i, j) = -sn * x1 + cs * x2;
    }
  }
  R.col(q).head(q + 1) = d.head(q + 1);
  act[q] = id;
  active[id] = 1;
  if (is_eq[id >> 1]) active[id ^ 1] = 1;
  ++q;
  return true;
}

// Removes working-set entry k: shifts R's later columns left and restores the triangle with
// rotations of the rows k.. of R (and columns of J).
void CondensedQpSolver::Workspace::DropFromFactor(int k) {
  active[act[k]] = 0;
  if (is_eq[act[k] >> 1]) active[act[k] ^ 1] = 0;
  for (int j = k; j + 1 < q; ++j) {
    act[j] = act[j + 1];
    lam[j] = lam[j + 1];
    R.col(j).head(j + 2) = R.col(j + 1).head(j + 2);
  }
  for (int j = k; j + 1 < q; ++j) {
    double cs, sn, rho;
    Givens(R(j, j), R(j + 1, j), &cs, &sn, &rho);
    R(j, j) = rho, R(j + 1, j) = 0;
    if (sn == 0) continue;
    for (int l = j + 1; l + 1 < q; ++l) {
      const double x1 = R(j, l), x2 = R(j + 1, l);
      R(j, l) = cs * x1 + sn * x2;
      R(j + 1, l) = -sn * x1 + cs * x2;
    }
    for (int i = 0; i < nv; ++i) {
      const double x1 = J(i, j), x2 = J(i, j + 1);
      J(i, j) = cs * x1 + sn * x2;
      J(i, j + 1) = -sn * x1 + cs * x2;
    }
  }
  --q;
  R.col(q).setZero();
  act[q] = -1;
}

// The minimiser on the working set as equalities: with H⁻¹ = J Jᵀ and N_Aᵀ H⁻¹ N_A = RᵀR,
//   w = b_A − N_Aᵀ v_unc,  y = R⁻ᵀ w,  v = v_unc + J₁ y,  λ = R⁻¹ y.
void CondensedQpSolver::Workspace::SolveEqp() {
  v = v_unc;
  for (int j = 0; j < q; ++j) w[j] = -SideValue(act[j]);  // b − nᵀv_unc
  auto y = w.head(q);
  R.topLeftCorner(q, q).transpose().triangularView<Eigen::Lower>().solveInPlace(y);
  v.noalias() += J.leftCols(q) * y;
  lam.head(q) = y;
  R.topLeftCorner(q, q).triangularView<Eigen::Upper>().solveInPlace(lam.head(q));
}

QpStatus CondensedQpSolver::Workspace::Run(const CondensedQpOptions& o, bool use_warm) {
  iterations = 0;
  q = 0;
  std::fill(active.begin(), active.end(), 0);
  R.setZero();
  // The first working set: the equalities, then the previous active inequalities.
  // An equality dependent on those before it is left out; if it is violated the main loop adds
  // its violated side (or proves the equalities inconsistent: kInfeasible).
  for (int row : used)
    if (is_eq[row]) AddToFactor(2 * row);
  for (int i = mg; i < num_rows; ++i)
    if (is_eq[i]) AddToFactor(2 * i);
  if (use_warm)
    for (int j = 0; j < warm_count; ++j) {
      const int id = warm[j], i = id >> 1;
      const double bound = (id & 1) ? hi[i] : lo[i];
      if (active[id] || is_eq[i] || !std::isfinite(bound)) continue;
      AddToFactor(id);
    }
  SolveEqp();
  // Drop the most negative inequality multiplier until the working set is dual feasible.
  for (;;) {
    int worst = -1;
    double most = 0;
    for (int j = 0; j < q; ++j)
      if (!is_eq[act[j] >> 1] && lam[j] < most) most = lam[j], worst = j;
    if (worst < 0) break;
    DropFromFactor(worst);
    ++iterations;
    SolveEqp();
  }
  for (;;) {
    if (!v.allFinite()) return QpStatus::kNumericalFailure;
    // The most violated side outside the working set.
    int p = -1;
    double worst = 0;
    auto check = [&](int i) {
      const double val = RowValue(i), xi = i < mg && row_xi[i] >= 0 ? v[row_xi[i]] : 0.0;
      const double tol_lo = o.feasibility_tolerance * std::max(1.0, std::abs(lo[i]));
      const double tol_hi = o.feasibility_tolerance * std::max(1.0, std::abs(hi[i]));
      const double s_lo = val + xi - lo[i], s_hi = hi[i] - val + xi;
      if (!active[2 * i] && s_lo < -tol_lo && s_lo < worst) worst = s_lo, p = 2 * i;
      if (!active[2 * i + 1] && s_hi < -tol_hi && s_hi < worst) worst = s_hi, p = 2 * i + 1;
    };
    for (int row : used) check(row);
    for (int i = mg; i < num_rows; ++i) check(i);
    if (p < 0) return QpStatus::kSolved;
    // Add p, with partial steps dropping blocking constraints.
    double lam_p = 0;
    for (;;) {
      if (iterations >= o.max_iterations) return QpStatus::kIterationLimit;
      SideNormalInJ(p);
      const double total = d.norm();
      const double orth2 = d.tail(nv - q).squaredNorm();
      z.noalias() = J.rightCols(nv - q) * d.tail(nv - q);
      auto rq = r.head(q);
      rq = d.head(q);
      R.topLeftCorner(q, q).triangularView<Eigen::Upper>().solveInPlace(rq);
      double t1 = kInf;
      int block = -1;
      for (int j = 0; j < q; ++j) {
        if (is_eq[act[j] >> 1] || !(rq[j] > 0)) continue;
        const double t = lam[j] / rq[j];
        if (t < t1) t1 = t, block = j;
      }
      const bool dependent = !(std::sqrt(orth2) > kDependent * total);
      // Full step: p becomes active (0 if rounding already satisfied it after partial steps).
      const double t2 = dependent ? kInf : std::max(-SideValue(p), 0.0) / orth2;
      if (!std::isfinite(t1) && !std::isfinite(t2)) return QpStatus::kInfeasible;
      const double t = std::min(t1, t2);
      if (!dependent) v.noalias() += t * z;
      lam.head(q) -= t * rq;
      lam_p += t;
      ++iterations;
      if (t2 <= t1) {
        if (!AddToFactor(p)) return QpStatus::kNumericalFailure;
        lam[q - 1] = lam_p;
        break;
      }
      lam[block] = 0;
      DropFromFactor(block);
    }
  }
}

// The stage-wise solution from v and the working set's multipliers (see the header).
void CondensedQpSolver::Workspace::Output(const StageQp& qp, RiccatiQpSolution* s) {
  for (int k = 0; k <= N; ++k) {
    ln_x[k].setZero(), ln_u[k].setZero(), ln_g[k].setZero(), lam_xi[k].setZero();
    s->lam_x_lo[k].setZero(), s->lam_x_hi[k].setZero(), s->lam_u_lo[k].setZero();
    s->lam_u_hi[k].setZero(), s->lam_g_lo[k].setZero(), s->lam_g_hi[k].setZero();
    s->slack[k].setZero();
  }
  // x_0, u, ξ from v; the states simulated.
  for (int i = 0; i < nx[0]; ++i) s->x[0][i] = x0_fixed[i] ? qp.x_lo[0][i] : v[x0_var[i]];
  for (int k = 0; k <= N; ++k) {
    s->u[k] = v.segment(u_off[k], nu[k]);
    for (int j = 0; j < ng[k]; ++j)
      if (xi_var[k][j] >= 0) s->slack[k][j] = v[xi_var[k][j]];
    if (k < N) {
      s->x[k + 1] = qp.b[k];
      s->x[k + 1].noalias() += qp.A[k] * s->x[k];
      s->x[k + 1].noalias() += qp.B[k] * s->u[k];
    }
  }
  // Multipliers of the working set, as net values λ_lo − λ_hi per row.
  for (int j = 0; j < q; ++j) {
    const int id = act[j], i = id >> 1;
    const double net = (id & 1) ? -lam[j] : lam[j];
    if (i < mg) {
      const int k = row_stage[i], c_ = row_comp[i];
      if (row_is_x[i]) {
        ln_x[k][c_] += net;
      } else {  // both sides of a soft row may be active: kept apart
        ln_g[k][c_] += net;
        ((id & 1) ? s->lam_g_hi[k][c_] : s->lam_g_lo[k][c_]) += lam[j];
      }
    } else {
      const int var = i - mg;
      if (var_kind[var] == 0) {
        ln_x[0][var_comp[var]] += net;
      } else if (var_kind[var] == 1) {
        ln_u[var_stage[var]][var_comp[var]] += net;
      } else {
        lam_xi[var_stage[var]][var_comp[var]] += net;
      }
    }
  }
  // π backward from the states' stationarity; then x_0's residual gives the fixed components'
  // multipliers.
  for (int k = N; k >= 1; --k) {
    Eigen::VectorXd& p = s->pi[k - 1];
    p.noalias() = qp.Q[k] * s->x[k];
    p.noalias() += qp.S[k].transpose() * s->u[k];
    p += qp.q[k] - ln_x[k];
    p.noalias() -= qp.C[k].transpose() * ln_g[k];
    if (k < N) p.noalias() += qp.A[k].transpose() * s->pi[k];
  }
  double res_stat = 0, res_eq = 0, viol = 0, comp = 0, objective = 0;
  int num_ineq = 0;
  for (int k = 0; k <= N; ++k) {
    rx[k].noalias() = qp.Q[k] * s->x[k];
    rx[k].noalias() += qp.S[k].transpose() * s->u[k];
    ru[k].noalias() = qp.R[k] * s->u[k];
    ru[k].noalias() += qp.S[k] * s->x[k];
    objective += 0.5 * (s->x[k].dot(rx[k]) + s->u[k].dot(ru[k])) + qp.q[k].dot(s->x[k]) +
                 qp.r[k].dot(s->u[k]);
    rx[k] += qp.q[k];
    ru[k] += qp.r[k];
    rx[k].noalias() -= qp.C[k].transpose() * ln_g[k];
    ru[k].noalias() -= qp.D[k].transpose() * ln_g[k];
    ru[k] -= ln_u[k];
    if (k < N) {
      rx[k].noalias() += qp.A[k].transpose() * s->pi[k];
      ru[k].noalias() += qp.B[k].transpose() * s->pi[k];
    }
    if (k > 0) rx[k] -= s->pi[k - 1];
    if (k == 0) {
      for (int i = 0; i < nx[0]; ++i)
        if (x0_fixed[i]) ln_x[0][i] = rx[0][i];  // ν: the residual the equality absorbs
    }
    rx[k] -= ln_x[k];
    res_stat = std::max({res_stat, InfNorm(rx[k]), InfNorm(ru[k])});
    // Sides: multipliers from the net values, violation and complementarity.
    auto side = [&](double val, double l, double h, double net, double xi, double* lam_lo,
                    double* lam_hi, bool fixed, bool split = true) {
      if (split) *lam_lo = std::max(net, 0.0), *lam_hi = std::max(-net, 0.0);
      if (fixed) return;  // an equality, not two sides
      if (l > -kInf) {
        const double cl = val + xi - l;
        viol = std::max(viol, -cl);
        comp += *lam_lo * std::max(cl, 0.0);
        ++num_ineq;
      }
      if (h < kInf) {
        const double ch = h + xi - val;
        viol = std::max(viol, -ch);
        comp += *lam_hi * std::max(ch, 0.0);
        ++num_ineq;
      }
    };
    for (int i = 0; i < nx[k]; ++i) {
      const double l = qp.x_lo[k][i], h = qp.x_hi[k][i];
      if (IsFixed(l, h)) res_eq = std::max(res_eq, std::abs(s->x[k][i] - l));
      side(s->x[k][i], l, h, ln_x[k][i], 0.0, &s->lam_x_lo[k][i], &s->lam_x_hi[k][i],
           IsFixed(l, h));
    }
    for (int i = 0; i < nu[k]; ++i) {
      const double l = qp.u_lo[k][i], h = qp.u_hi[k][i];
      if (IsFixed(l, h)) res_eq = std::max(res_eq, std::abs(s->u[k][i] - l));
      side(s->u[k][i], l, h, ln_u[k][i], 0.0, &s->lam_u_lo[k][i], &s->lam_u_hi[k][i],
           IsFixed(l, h));
    }
    for (int j = 0; j < ng[k]; ++j) {
      const double val = qp.C[k].row(j).dot(s->x[k]) + qp.D[k].row(j).dot(s->u[k]);
      const double xi = s->slack[k][j];
      const bool equality = is_eq[grow[k][j]];  // a free net multiplier
      side(val, qp.g_lo[k][j], qp.g_hi[k][j], ln_g[k][j], xi, &s->lam_g_lo[k][j],
           &s->lam_g_hi[k][j], false, equality);
      if (xi_var[k][j] >= 0) {
        const double Z = qp.soft_quadratic[k][j], zl = qp.soft_linear[k][j];
        objective += (0.5 * Z * xi + zl) * xi;
        const double r_xi = Z * xi + zl - s->lam_g_lo[k][j] - s->lam_g_hi[k][j] - lam_xi[k][j];
        res_stat = std::max(res_stat, std::abs(r_xi));
        viol = std::max(viol, -xi);
        comp += lam_xi[k][j] * std::max(xi, 0.0);
        ++num_ineq;
      }
    }
    if (k < N) {
      tmp_x.head(nx[k + 1]) = qp.b[k] - s->x[k + 1];
      tmp_x.head(nx[k + 1]).noalias() += qp.A[k] * s->x[k];
      tmp_x.head(nx[k + 1]).noalias() += qp.B[k] * s->u[k];
      if (nx[k + 1] > 0) res_eq = std::max(res_eq, tmp_x.head(nx[k + 1]).lpNorm<Eigen::Infinity>());
    }
  }
  s->objective = objective;
  s->res_stationarity = res_stat;
  s->res_equality = res_eq;
  s->res_inequality = std::max(viol, 0.0);
  s->mu = num_ineq > 0 ? comp / num_ineq : 0.0;
  s->polished = false;
}

namespace {

void CheckSizes(const StageQp& qp) {
  const int N = qp.horizon;
  const size_t n = N + 1;
  auto bad = [](const char* what) {
    throw std::invalid_argument(std::string("StageQp: wrong size of ") + what);
  };
  if (N < 1 || qp.nx.size() != n || qp.nu.size() != n || qp.ng.size() != n) bad("nx/nu/ng");
  if (qp.A.size() != static_cast<size_t>(N) || qp.B.size() != static_cast<size_t>(N) ||
      qp.b.size() != static_cast<size_t>(N))
    bad("A/B/b");
  for (const auto* v : {&qp.Q, &qp.R, &qp.S, &qp.C, &qp.D})
    if (v->size() != n) bad("Q/R/S/C/D");
  for (const auto* v : {&qp.q, &qp.r, &qp.x_lo, &qp.x_hi, &qp.u_lo, &qp.u_hi, &qp.g_lo, &qp.g_hi,
                        &qp.soft_quadratic, &qp.soft_linear})
    if (v->size() != n) bad("vectors");
  for (int k = 0; k <= N; ++k) {
    const int nx = qp.nx[k], nu = qp.nu[k], ng = qp.ng[k];
    if (k < N) {
      const int nxn = qp.nx[k + 1];
      if (qp.A[k].rows() != nxn || qp.A[k].cols() != nx || qp.B[k].rows() != nxn ||
          qp.B[k].cols() != nu || qp.b[k].size() != nxn)
        bad("A/B/b");
    }
    if (qp.Q[k].rows() != nx || qp.Q[k].cols() != nx || qp.R[k].rows() != nu ||
        qp.R[k].cols() != nu || qp.S[k].rows() != nu || qp.S[k].cols() != nx ||
        qp.q[k].size() != nx || qp.r[k].size() != nu)
      bad("Q/R/S/q/r");
    if (qp.x_lo[k].size() != nx || qp.x_hi[k].size() != nx || qp.u_lo[k].size() != nu ||
        qp.u_hi[k].size() != nu)
      bad("bounds");
    if (qp.C[k].rows() != ng || qp.C[k].cols() != nx || qp.D[k].rows() != ng ||
        qp.D[k].cols() != nu || qp.g_lo[k].size() != ng || qp.g_hi[k].size() != ng ||
        qp.soft_quadratic[k].size() != ng || qp.soft_linear[k].size() != ng)
      bad("C/D/g/soft");
  }
}

bool SolutionFits(const StageQp& qp, const RiccatiQpSolution& s) {
  const size_t n = qp.horizon + 1;
  if (s.x.size() != n || s.u.size() != n || s.pi.size() != n - 1 || s.lam_x_lo.size() != n ||
      s.lam_x_hi.size() != n || s.lam_u_lo.size() != n || s.lam_u_hi.size() != n ||
      s.lam_g_lo.size() != n || s.lam_g_hi.size() != n || s.slack.size() != n)
    return false;
  for (size_t k = 0; k < n; ++k) {
    if (s.x[k].size() != qp.nx[k] || s.u[k].size() != qp.nu[k] || s.slack[k].size() != qp.ng[k] ||
        s.lam_x_lo[k].size() != qp.nx[k] || s.lam_u_lo[k].size() != qp.nu[k] ||
        s.lam_g_lo[k].size() != qp.ng[k] || s.lam_x_hi[k].size() != qp.nx[k] ||
        s.lam_u_hi[k].size() != qp.nu[k] || s.lam_g_hi[k].size() != qp.ng[k])
      return false;
    if (k + 1 < n && s.pi[k].size() != qp.nx[k + 1]) return false;
  }
  return true;
}

void SizeSolution(const StageQp& qp, RiccatiQpSolution* s) {
  const int n = qp.horizon + 1;
  for (auto* v : {&s->x, &s->u, &s->lam_x_lo, &s->lam_x_hi, &s->lam_u_lo, &s->lam_u_hi,
                  &s->lam_g_lo, &s->lam_g_hi, &s->slack})
    v->resize(n);
  s->pi.resize(qp.horizon);
  for (int k = 0; k < n; ++k) {
    s->x[k].setZero(qp.nx[k]);
    s->u[k].setZero(qp.nu[k]);
    s->lam_x_lo[k].setZero(qp.nx[k]);
    s->lam_x_hi[k].setZero(qp.nx[k]);
    s->lam_u_lo[k].setZero(qp.nu[k]);
    s->lam_u_hi[k].setZero(qp.nu[k]);
    s->lam_g_lo[k].setZero(qp.ng[k]);
    s->lam_g_hi[k].setZero(qp.ng[k]);
    s->slack[k].setZero(qp.ng[k]);
    if (k < qp.horizon) s->pi[k].setZero(qp.nx[k + 1]);
  }
}

}  // namespace

CondensedQpSolver::CondensedQpSolver(const CondensedQpOptions& options)
    : options_(options), ws_(std::make_unique<Workspace>()) {}
CondensedQpSolver::~CondensedQpSolver() = default;
CondensedQpSolver::CondensedQpSolver(CondensedQpSolver&&) noexcept = default;
CondensedQpSolver& CondensedQpSolver::operator=(CondensedQpSolver&&) noexcept = default;

void CondensedQpSolver::Setup(const StageQp& qp, RiccatiQpSolution* solution) {
  CheckSizes(qp);
  ws_->Size(qp);
  SizeSolution(qp, solution);
}

void CondensedQpSolver::ResetWarmStart() { ws_->warm_valid = false; }
int CondensedQpSolver::num_variables() const { return ws_->nv; }
int CondensedQpSolver::num_rows() const { return static_cast<int>(ws_->used.size()); }
int CondensedQpSolver::num_active() const { return ws_->q; }

QpStatus CondensedQpSolver::Solve(const StageQp& qp, RiccatiQpSolution* solution) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("CondensedQpOptions: " + why);
  CheckSizes(qp);
  Workspace& ws = *ws_;
  if (!SolutionFits(qp, *solution)) SizeSolution(qp, solution);
  solution->iterations = 0;
  solution->polished = false;
  auto fail = [&](QpStatus status) {
    solution->status = status;
    solution->objective = std::numeric_limits<double>::quiet_NaN();
    ws.warm_valid = false;
    return status;
  };
  if (!AllFinite(qp.A) || !AllFinite(qp.B) || !AllFinite(qp.b) || !AllFinite(qp.Q) ||
      !AllFinite(qp.R) || !AllFinite(qp.S) || !AllFinite(qp.q) || !AllFinite(qp.r) ||
      !AllFinite(qp.C) || !AllFinite(qp.D) || !AllFinite(qp.soft_quadratic) ||
      !AllFinite(qp.soft_linear) || !NoNaN(qp.x_lo) || !NoNaN(qp.x_hi) || !NoNaN(qp.u_lo) ||
      !NoNaN(qp.u_hi) || !NoNaN(qp.g_lo) || !NoNaN(qp.g_hi))
    return fail(QpStatus::kNumericalFailure);
  if (ws.N != qp.horizon || !ws.SamePattern(qp)) ws.Size(qp);
  ws.Condense(qp);
  for (int k = 0; k <= ws.N; ++k)
    for (int j = 0; j < ws.ng[k]; ++j) {
      const int xv = ws.xi_var[k][j];
      if (xv >= 0 && !(ws.H(xv, xv) > 0)) ws.H(xv, xv) = options_.soft_regularization;
    }
  if (!ws.Factor(options_.regularization)) return fail(QpStatus::kNumericalFailure);
  const QpStatus status = ws.Run(options_, options_.warm_start && ws.warm_valid);
  solution->iterations = 1 + ws.iterations;  // the first working set's equality QP, then changes
  ws.Output(qp, solution);
  solution->status = status;
  // The working set for the next solve (inequalities only; the equalities are always in).
  ws.warm_count = 0;
  if (status == QpStatus::kSolved) {
    for (int j = 0; j < ws.q; ++j)
      if (!ws.is_eq[ws.act[j] >> 1]) ws.warm[ws.warm_count++] = ws.act[j];
    ws.warm_valid = true;
  } else {
    ws.warm_valid = false;
  }
  if (status == QpStatus::kSolved && !std::isfinite(solution->objective))
    solution->status = QpStatus::kNumericalFailure;
  return solution->status;
}

}  // namespace softmpc
