#include "optimal_control/riccati_qp.h"

#include "optimal_control/stage_kernels.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace softmpc {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Fraction of the distance to the boundary s, λ, ξ > 0 that one step may cover.
constexpr double kFractionToBoundary = 0.995;
// Infeasibility certificate thresholds (see Workspace::Infeasible).
constexpr double kDualBlowUp = 1e6;
constexpr double kCertificateMargin = 1e3;
// Active-set polish: weight 1/δ = 1e8 of an active side (absolute: relative to a max-|H_ii|
// scale it is too large for the weakly weighted directions of scaled MPC problems, whose
// Riccati matrices then lose their O(1) part to rounding; refinement removes the O(δ) error
// either way); at most kPolishSteps refinement solves; acceptance tolerances (relative to the
// residual scales).
constexpr double kPolishDelta = 1e-8;
constexpr int kPolishSteps = 6;
constexpr double kPolishFeasibility = 1e-12;
constexpr double kPolishDual = 1e-12;
constexpr double kPolishStationarity = 1e-10;  // or the IPM tolerance if tighter

double InfNorm(const Eigen::VectorXd& v) { return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0; }

}  // namespace

void StageQp::Resize(const std::vector<int>& nx_in, const std::vector<int>& nu_in,
                     const std::vector<int>& ng_in) {
  if (nx_in.empty() || nx_in.size() != nu_in.size() || nx_in.size() != ng_in.size())
    throw std::invalid_argument("StageQp::Resize: nx, nu, ng must have the same length N+1 ≥ 2");
  horizon = static_cast<int>(nx_in.size()) - 1;
  nx = nx_in;
  nu = nu_in;
  ng = ng_in;
  const int n = horizon + 1;
  A.resize(horizon), B.resize(horizon), b.resize(horizon);
  Q.resize(n), R.resize(n), S.resize(n), q.resize(n), r.resize(n);
  x_lo.resize(n), x_hi.resize(n), u_lo.resize(n), u_hi.resize(n);
  C.resize(n), D.resize(n), g_lo.resize(n), g_hi.resize(n);
  soft_quadratic.resize(n), soft_linear.resize(n);
  for (int k = 0; k < n; ++k) {
    if (k < horizon) {
      A[k].setZero(nx[k + 1], nx[k]);
      B[k].setZero(nx[k + 1], nu[k]);
      b[k].setZero(nx[k + 1]);
    }
    Q[k].setZero(nx[k], nx[k]);
    R[k].setZero(nu[k], nu[k]);
    S[k].setZero(nu[k], nx[k]);
    q[k].setZero(nx[k]);
    r[k].setZero(nu[k]);
    x_lo[k].setConstant(nx[k], -kInf);
    x_hi[k].setConstant(nx[k], kInf);
    u_lo[k].setConstant(nu[k], -kInf);
    u_hi[k].setConstant(nu[k], kInf);
    C[k].setZero(ng[k], nx[k]);
    D[k].setZero(ng[k], nu[k]);
    g_lo[k].setConstant(ng[k], -kInf);
    g_hi[k].setConstant(ng[k], kInf);
    soft_quadratic[k].setZero(ng[k]);
    soft_linear[k].setZero(ng[k]);
  }
}

int StageQp::num_primal() const {
  int n = 0;
  for (int k = 0; k <= horizon; ++k) n += nx[k] + nu[k];
  return n;
}

const char* ToString(QpStatus status) {
  switch (status) {
    case QpStatus::kSolved: return "solved";
    case QpStatus::kIterationLimit: return "iteration_limit";
    case QpStatus::kInfeasible: return "infeasible";
    case QpStatus::kNumericalFailure: return "numerical_failure";
    case QpStatus::kAcceptable: return "acceptable";
  }
  return "unknown";
}

bool RiccatiQpOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (max_iterations < 0) return fail("max_iterations must be ≥ 0");
  if (!(tolerance > 0)) return fail("tolerance must be > 0");
  if (!(regularization >= 0)) return fail("regularization must be ≥ 0");
  if (!(acceptable_tolerance > 0)) return fail("acceptable_tolerance must be > 0");
  if (!(max_wall_time_s > 0)) return fail("max_wall_time_s must be > 0");
  if (!(warm_mu0 > 0) || !std::isfinite(warm_mu0)) return fail("warm_mu0 must be finite and > 0");
  if (!(warm_slack_min > 0) || !std::isfinite(warm_slack_min))
    return fail("warm_slack_min must be finite and > 0");
  if (warm_max_iterations < 1) return fail("warm_max_iterations must be ≥ 1");
  if (warm_probe_iterations < 0) return fail("warm_probe_iterations must be ≥ 0");
  if (!(warm_min_step >= 0 && warm_min_step < 1)) return fail("warm_min_step must be in [0, 1)");
  return true;
}

// Per stage, the inequality rows are stacked as a = G [x; u] with G = [I 0; 0 I; C D]
// (m = nx + nu + ng rows). Row i has a lower side a + ξ − lo = s_lo ≥ 0 and an upper side
// hi + ξ − a = s_hi ≥ 0 (ξ only on soft general rows, kept > 0 itself with multiplier λ_ξ);
// an absent side has mask 0, s = 1, λ = 0 and takes no part in any sum.
struct RiccatiQpSolver::Workspace {
  struct Stage {
    int nx = 0, nu = 0, ng = 0, nxn = 0, m = 0;  // nxn: nx_{k+1} (0 at k = N)
    Eigen::VectorXd lo, hi, has_lo, has_hi, soft;  // bounds with ±∞ → 0, masks 1/0
    Eigen::VectorXd x, u, pi, s_lo, s_hi, lam_lo, lam_hi, xi, lam_xi;  // iterate
    // Residuals: stationarity (x, u, ξ), dynamics, c − s per side, and the row values a.
    Eigen::VectorXd rx, ru, rxi, rdyn, rc_lo, rc_hi, a, lam_net, fx, fu;
    Eigen::VectorXd rs_lo, rs_hi, rs_xi;  // complementarity right-hand sides sλ − σμ (+ corr.)
    // Condensed barrier terms per row: Σ_a, ρ_a; soft rows: W = Z + Σ_lo + Σ_hi + Σ_ξ,
    // d = Σ_lo − Σ_hi and the ξ right-hand side w.
    Eigen::VectorXd sig, rho, W, d, w;
    // 1/s per side (0 for an absent side), set by Factor for the Newton solves that use its
    // factorisation (the slacks do not change in between).
    Eigen::VectorXd inv_lo, inv_hi;
    Eigen::MatrixXd Hxx, Hux, Huu, P, PA, PB, Y, SC, SD;
    // Structural zeros, found by Load: the nonzero rows of A_k (ra) and B_k (rb) and the nonzero
    // columns of C_k (cc), with those rows / columns packed into Ac, Bc, Cc (top rows / left
    // columns used; full-size buffers, so that a changed pattern does not allocate). The
    // factorisation multiplies only these: MPC stages carry delayed inputs (rows of A that are
    // zero, rows of B that are a selection) and rows on a few states (C mostly zero columns).
    std::vector<int> ra, rb, cc;
    Eigen::MatrixXd Ac, Bc, Cc;
    // For the solver's own kernels (stage_kernels.h): the packed rows transposed, Acᵀ (nx × na)
    // and Bcᵀ (nu × nb), and −Yᵀ (nx × nu).
    Eigen::MatrixXd AcT, BcT, YTn;
    // Gathers of the factorisation: P_{k+1}(:, ra), rows of P_{k+1} A, P_{k+1}(rb, rb), the
    // packed Σ C, its products with C and D.
    Eigen::MatrixXd Pg, Rg, Pbb, PBc, SCc, Tcc, Tuc;
    Eigen::VectorXd hx, hu, p, l, v;
    Eigen::LLT<Eigen::MatrixXd> llt;
    Eigen::MatrixXd Lu;  // with small_kernels: the Cholesky factor of H_uu (lower triangle)
    Eigen::VectorXd Lu_inv;  // the reciprocals of its diagonal
    Eigen::VectorXd dx, du, dpi, da, ds_lo, ds_hi, dlam_lo, dlam_hi, dxi, dlam_xi;  // step
    // Polish: 1 on an active side, 0 otherwise (the λ coefficient of the Newton rows while the
    // true multipliers stay in lam_lo, lam_hi; swapped in around Factor and SolveNewton).
    Eigen::VectorXd pc_lo, pc_hi;
    // Fixed bounds (lo = hi on an x or u component): no sides, an equality a_i = v_i with a free
    // multiplier ν_i (Lagrangian term −ν_i (a_i − v_i)); its residual a_i − v_i is kept in
    // rc_lo[i]. Zx, Zu: the backward pass's p_k and l_k (cost-to-go gradient and
    // L⁻¹ h_u) of the primal response M⁻¹ e_j to a unit stationarity residual on each
    // fixed component j of the whole QP (columns in Workspace::fixed order). The Newton systems
    // carry the augmented term γ_i (a_i − v_i)² of each (γ_i = max(1, |H_ii|), in fix_gamma):
    // it leaves their solution unchanged, as the equality holds exactly, and keeps the Riccati
    // recursion definite where only the equality fixes a direction (a fixed x_0).
    Eigen::VectorXd fixed, fix_val, fix_gamma, nu_fix, dnu;
    Eigen::MatrixXd Zx, Zu;
    // Iterative refinement: the right-hand sides of a correction solve (stationarity residual
    // of the linear system, the rest 0), swapped in for rx…rs_xi, and the saved step.
    struct {
      Eigen::VectorXd rx, ru, rxi, rdyn, rc_lo, rc_hi, rs_lo, rs_hi, rs_xi;
    } alt;
    struct {
      Eigen::VectorXd dx, du, dpi, ds_lo, ds_hi, dlam_lo, dlam_hi, dxi, dlam_xi, dnu;
    } saved;
    void SwapRhs() {
      rx.swap(alt.rx), ru.swap(alt.ru), rxi.swap(alt.rxi), rdyn.swap(alt.rdyn);
      rc_lo.swap(alt.rc_lo), rc_hi.swap(alt.rc_hi), rs_lo.swap(alt.rs_lo);
      rs_hi.swap(alt.rs_hi), rs_xi.swap(alt.rs_xi);
    }
  };
  std::vector<int> nx, nu, ng;
  std::vector<Stage> st;
  Eigen::LLT<Eigen::MatrixXd> llt0;  // of P_0, for the free initial state step
  Eigen::MatrixXd L0, Lf;            // with small_kernels: the Cholesky factors of P_0 and S
  Eigen::VectorXd L0_inv, Lf_inv;    // and the reciprocals of their diagonals
  // The fixed components (stage, row index i < nx + nu), the Schur complement
  // S = E M⁻¹ Eᵀ of their equalities, its factor and the multiplier step's right-hand side.
  std::vector<std::pair<int, int>> fixed;
  Eigen::MatrixXd schur;
  Eigen::LLT<Eigen::MatrixXd> llt_fixed;
  Eigen::VectorXd fixed_rhs;
  Eigen::MatrixXd Z0;  // P_0⁻¹ p_0 of the unit responses
  bool small_kernels = true;          // RiccatiQpOptions::small_kernels
  bool factored_this_solve = false;   // the stage factors are of this Solve's last iterate

  // The stage products of the residuals and Newton solves, y += α M x (α = ±1): by
  // stage_kernels.h with small_kernels, else by Eigen (the earlier code, same expressions). The
  // structured ones use the nonzero rows of A_k, B_k and the nonzero columns of C_k (Load).
  template <typename X, typename Y>
  void Mv(const Eigen::MatrixXd& M, const X& x, Y&& y, double alpha = 1.0) const {
    if (!small_kernels) {
      if (alpha > 0) y.noalias() += M * x;
      else y.noalias() -= M * x;
      return;
    }
    const int rows = static_cast<int>(M.rows()), cols = static_cast<int>(M.cols());
    stage_kernels::AddProduct<false, false>(rows, y.data(), rows, M.data(), rows, nullptr,
                                            x.data(), cols, nullptr, cols, 1, alpha);
  }
  template <typename X, typename Y>
  void Mtv(const Eigen::MatrixXd& M, const X& x, Y&& y, double alpha = 1.0) const {
    if (!small_kernels) {
      if (alpha > 0) y.noalias() += M.transpose() * x;
      else y.noalias() -= M.transpose() * x;
      return;
    }
    stage_kernels::AddTransposedProduct(static_cast<int>(M.rows()), static_cast<int>(M.cols()),
                                        M.data(), static_cast<int>(M.rows()), x.data(), y.data(),
                                        alpha);
  }
  // X ← L_k⁻¹ X and x ← L_k⁻ᵀ x with stage k's input factor (H_uu = L Lᵀ).
  template <typename X>
  void SolveL(const Stage& s, X&& x) const {
    if (!small_kernels) return s.llt.matrixL().solveInPlace(x);
    stage_kernels::LowerSolve(s.nu, s.Lu.data(), s.nu, s.Lu_inv.data(), x.data(), s.nu,
                              static_cast<int>(x.cols()));
  }
  template <typename X>
  void SolveLt(const Stage& s, X&& x) const {
    if (!small_kernels) return s.llt.matrixU().solveInPlace(x);
    stage_kernels::UpperSolve(s.nu, s.Lu.data(), s.nu, s.Lu_inv.data(), x.data());
  }
  // y += α A_kᵀ v, y += α B_kᵀ v, y += α C_k x, y += α C_kᵀ r.
  template <typename X, typename Y>
  void AtV(const StageQp& qp, int k, const X& v, Y&& y, double alpha = 1.0) const {
    if (!small_kernels) return Mtv(qp.A[k], v, y, alpha);
    PackedMv(st[k].nx, st[k].AcT, st[k].ra, v, y, alpha);
  }
  template <typename X, typename Y>
  void BtV(const StageQp& qp, int k, const X& v, Y&& y, double alpha = 1.0) const {
    if (!small_kernels) return Mtv(qp.B[k], v, y, alpha);
    PackedMv(st[k].nu, st[k].BcT, st[k].rb, v, y, alpha);
  }
  template <typename X, typename Y>
  void CX(const StageQp& qp, int k, const X& x, Y&& y, double alpha = 1.0) const {
    if (!small_kernels) return Mv(qp.C[k], x, y, alpha);
    PackedMv(st[k].ng, st[k].Cc, st[k].cc, x, y, alpha);
  }
  // y(0:rows) += α Σ_p M(:, p) x(index[p]): a packed block of Load (rows × index.size() used,
  // leading dimension rows) times the entries of x it belongs to.
  template <typename X, typename Y>
  static void PackedMv(int rows, const Eigen::MatrixXd& M, const std::vector<int>& index,
                       const X& x, Y&& y, double alpha) {
    stage_kernels::AddProduct<false, true>(rows, y.data(), rows, M.data(), rows, nullptr,
                                           x.data(), 0, index.data(),
                                           static_cast<int>(index.size()), 1, alpha);
  }
  template <typename X, typename Y>
  void CtV(const StageQp& qp, int k, const X& r, Y&& y, double alpha = 1.0) const {
    if (!small_kernels) return Mtv(qp.C[k], r, y, alpha);
    const Stage& s = st[k];
    for (std::size_t a = 0; a < s.cc.size(); ++a) {
      const double* c = s.Cc.data() + static_cast<long>(s.ng) * a;
      double acc = 0;
      for (int i = 0; i < s.ng; ++i) acc += c[i] * r[i];
      y[s.cc[a]] += alpha * acc;
    }
  }
  int num_ineq = 0;                  // sides and soft ξ ≥ 0 counted in μ
  double scale_d = 1, scale_p = 1, mu = 0, objective = 0;
  double res_stat = 0, res_eq = 0, res_rc = 0, res_viol = 0;
  double cert_res = 0, cert_gap = 0, dual_max = 0, primal_max = 0;

  void Size(const StageQp& qp);
  bool Load(const StageQp& qp);
  // mu0 > 0: the small-μ start of RiccatiQpOptions::kSmallMu (s ≥ s_min, λ = mu0 / s); else
  // the cold one (s ≥ 1, λ = 1).
  void Initialize(const StageQp& qp, const RiccatiQpSolution* warm, double mu0 = 0,
                  double s_min = 1);
  void Residuals(const StageQp& qp);
  // Residuals' per-row part on rows o..o+n of a stage, ξ the rows' slack term (0 for bounds):
  // r_c per side, the violation, λ_net = λ_lo − λ_hi, sᵀλ into *comp and the certificate's
  // gap and dual size.
  template <typename Xi>
  void RowResiduals(Stage* st_k, int o, int n, const Xi& xi, double* comp) {
    if (n == 0) return;
    Stage& s = *st_k;
    const auto a = s.a.segment(o, n).array(), lo = s.lo.segment(o, n).array(),
               hi = s.hi.segment(o, n).array(), has_lo = s.has_lo.segment(o, n).array(),
               has_hi = s.has_hi.segment(o, n).array(), lam_lo = s.lam_lo.segment(o, n).array(),
               lam_hi = s.lam_hi.segment(o, n).array(), s_lo = s.s_lo.segment(o, n).array(),
               s_hi = s.s_hi.segment(o, n).array();
    const auto c_lo = a + xi - lo;
    const auto c_hi = hi + xi - a;
    auto rc_lo = s.rc_lo.segment(o, n).array(), rc_hi = s.rc_hi.segment(o, n).array();
    rc_lo = has_lo * (c_lo - s_lo);
    rc_hi = has_hi * (c_hi - s_hi);
    res_rc = std::max({res_rc, rc_lo.abs().maxCoeff(), rc_hi.abs().maxCoeff()});
    res_viol = std::max({res_viol, (-has_lo * c_lo).maxCoeff(), (-has_hi * c_hi).maxCoeff()});
    s.lam_net.segment(o, n).array() = lam_lo - lam_hi;
    *comp += (s_lo * lam_lo + s_hi * lam_hi).sum();
    cert_gap += (lam_lo * lo - lam_hi * hi).sum();
    dual_max = std::max({dual_max, lam_lo.maxCoeff(), lam_hi.maxCoeff()});
  }
  bool Factor(const StageQp& qp, double regularization);
  void FactorTermsEigen(const StageQp& qp, int k);
  void FactorTermsSmall(const StageQp& qp, int k);
  void SolveNewton(const StageQp& qp);
  void SolvePrimal(const StageQp& qp);
  void Rollout(const StageQp& qp);
  void CorrectFixed(const StageQp& qp);
  void RowSteps(const StageQp& qp);
  bool FactorFixed(const StageQp& qp);
  double NewtonResidual(const StageQp& qp, bool fresh);
  void Refine(const StageQp& qp, double threshold);
  double MaxStep() const;
  void Update(double alpha);
  bool Infeasible() const;
  bool Polish(const StageQp& qp, double tolerance, double regularization, bool refactor);
  // The polish's guess for row i of stage s (see Polish): a side is active when λ > s, both
  // sides of lo = hi are (unless its soft slack is free); ξ is free when ξ > λ_ξ and a side is
  // active.
  static void GuessActive(const Stage& s, int i, bool* act_lo, bool* act_hi, bool* free_xi) {
    const int j = i - s.nx - s.nu;
    const bool soft = j >= 0 && s.soft[j] > 0;
    *act_lo = s.has_lo[i] > 0 && s.lam_lo[i] > s.s_lo[i];
    *act_hi = s.has_hi[i] > 0 && s.lam_hi[i] > s.s_hi[i];
    *free_xi = soft && s.xi[j] > s.lam_xi[j] && (*act_lo || *act_hi);
    if (s.has_lo[i] > 0 && s.has_hi[i] > 0 && s.lo[i] == s.hi[i] && !*free_xi)
      *act_lo = *act_hi = true;
  }
  // Whether the polish's guess has an active side at all (else its equality QP keeps only the
  // dynamics and the fixed components: the polish cannot change the active set, it only
  // removes the inactive sides' O(μ) barrier terms, and needs no factorisation of its own).
  bool GuessHasActiveSide() const {
    for (const Stage& s : st)
      for (int i = 0; i < s.m; ++i) {
        bool act_lo, act_hi, free_xi;
        GuessActive(s, i, &act_lo, &act_hi, &free_xi);
        if (act_lo || act_hi) return true;
      }
    return false;
  }
  void SwapPolishCoefficients() {
    for (Stage& s : st) s.lam_lo.swap(s.pc_lo), s.lam_hi.swap(s.pc_hi);
  }
};

namespace {

template <typename T>
bool SameSizes(const std::vector<T>& v, size_t n) {
  return v.size() == n;
}

// x · 0 is ±0 for a finite x and NaN for ±∞ or NaN, so the sum is 0 exactly when every entry is
// finite (a vectorised reduction, unlike allFinite()'s coefficient-wise early exit).
template <typename Derived>
bool Finite(const Eigen::DenseBase<Derived>& m) {
  return m.size() == 0 || (m.derived().array() * 0.0).sum() == 0.0;
}
bool AllFinite(const std::vector<Eigen::MatrixXd>& v) {
  for (const auto& m : v)
    if (!Finite(m)) return false;
  return true;
}
bool AllFinite(const std::vector<Eigen::VectorXd>& v) {
  for (const auto& m : v)
    if (!Finite(m)) return false;
  return true;
}
// Bounds may be ±∞ but not NaN.
bool NoNaN(const std::vector<Eigen::VectorXd>& v) {
  for (const auto& m : v)
    if (m.array().isNaN().any()) return false;
  return true;
}

void CheckSizes(const StageQp& qp) {
  const int N = qp.horizon;
  const size_t n = N + 1;
  auto bad = [](const char* what) {
    throw std::invalid_argument(std::string("StageQp: wrong size of ") + what);
  };
  if (N < 1 || qp.nx.size() != n || qp.nu.size() != n || qp.ng.size() != n) bad("nx/nu/ng");
  if (!SameSizes(qp.A, N) || !SameSizes(qp.B, N) || !SameSizes(qp.b, N)) bad("A/B/b");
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

// Factors H (in place: its diagonal is regularised if needed) into llt. The regularisation
// δ = regularization · max(1, max |H_ii|) is added only when the plain factorisation fails or
// its pivots span more than ~1/(100 ε) (near-singular). False: failed even with δ.
bool FactorSpd(Eigen::MatrixXd* H, Eigen::LLT<Eigen::MatrixXd>* llt, double regularization) {
  if (H->rows() == 0) return true;
  auto well_conditioned = [&]() {
    if (llt->info() != Eigen::Success) return false;
    const auto diag = llt->matrixLLT().diagonal();
    const double lo = diag.minCoeff(), hi = diag.maxCoeff();
    return std::isfinite(hi) && lo * lo > 100 * std::numeric_limits<double>::epsilon() * hi * hi;
  };
  llt->compute(*H);
  if (well_conditioned()) return true;
  H->diagonal().array() +=
      regularization * std::max(1.0, H->diagonal().cwiseAbs().maxCoeff());
  llt->compute(*H);
  return llt->info() == Eigen::Success && llt->matrixLLT().diagonal().allFinite() &&
         llt->matrixLLT().diagonal().minCoeff() > 0;
}

// FactorSpd with stage_kernels::Cholesky into L (the same decisions: regularised only when the
// plain factor fails or its pivots span more than ~1/(100 ε)).
bool FactorSpdSmall(Eigen::MatrixXd* H, Eigen::MatrixXd* L, Eigen::VectorXd* inv_diag,
                    double regularization) {
  const int n = static_cast<int>(H->rows());
  if (n == 0) return true;
  auto factor = [&]() {
    return stage_kernels::Cholesky(n, H->data(), n, L->data(), n, inv_diag->data());
  };
  auto pivots_ok = [&]() {
    double lo = kInf, hi = 0;
    for (int i = 0; i < n; ++i) lo = std::min(lo, (*L)(i, i)), hi = std::max(hi, (*L)(i, i));
    return std::isfinite(hi) && lo * lo > 100 * std::numeric_limits<double>::epsilon() * hi * hi;
  };
  if (factor() && pivots_ok()) return true;
  H->diagonal().array() +=
      regularization * std::max(1.0, H->diagonal().cwiseAbs().maxCoeff());
  if (!factor()) return false;
  for (int i = 0; i < n; ++i)
    if (!std::isfinite((*L)(i, i))) return false;
  return true;
}

}  // namespace

void RiccatiQpSolver::Workspace::Size(const StageQp& qp) {
  nx = qp.nx, nu = qp.nu, ng = qp.ng;
  const int N = qp.horizon;
  st.assign(N + 1, Stage());
  for (int k = 0; k <= N; ++k) {
    Stage& s = st[k];
    s.nx = nx[k], s.nu = nu[k], s.ng = ng[k], s.nxn = k < N ? nx[k + 1] : 0;
    s.m = s.nx + s.nu + s.ng;
    for (auto* v : {&s.lo, &s.hi, &s.has_lo, &s.has_hi, &s.s_lo, &s.s_hi, &s.lam_lo, &s.lam_hi,
                    &s.rc_lo, &s.rc_hi, &s.a, &s.lam_net, &s.rs_lo, &s.rs_hi, &s.sig, &s.rho,
                    &s.da, &s.ds_lo, &s.ds_hi, &s.dlam_lo, &s.dlam_hi, &s.pc_lo, &s.pc_hi,
                    &s.fixed, &s.fix_val, &s.fix_gamma, &s.nu_fix, &s.dnu, &s.saved.dnu,
                    &s.inv_lo, &s.inv_hi})
      v->setZero(s.m);
    for (auto* v : {&s.soft, &s.xi, &s.lam_xi, &s.rxi, &s.rs_xi, &s.W, &s.d, &s.w, &s.dxi,
                    &s.dlam_xi})
      v->setZero(s.ng);
    for (auto* v : {&s.alt.rc_lo, &s.alt.rc_hi, &s.alt.rs_lo, &s.alt.rs_hi, &s.saved.ds_lo,
                    &s.saved.ds_hi, &s.saved.dlam_lo, &s.saved.dlam_hi})
      v->setZero(s.m);
    for (auto* v : {&s.alt.rxi, &s.alt.rs_xi, &s.saved.dxi, &s.saved.dlam_xi}) v->setZero(s.ng);
    for (auto* v : {&s.x, &s.rx, &s.fx, &s.hx, &s.p, &s.dx, &s.alt.rx, &s.saved.dx})
      v->setZero(s.nx);
    for (auto* v : {&s.u, &s.ru, &s.fu, &s.hu, &s.l, &s.du, &s.alt.ru, &s.saved.du})
      v->setZero(s.nu);
    for (auto* v : {&s.pi, &s.rdyn, &s.v, &s.dpi, &s.alt.rdyn, &s.saved.dpi}) v->setZero(s.nxn);
    s.Hxx.setZero(s.nx, s.nx);
    s.Hux.setZero(s.nu, s.nx);
    s.Huu.setZero(s.nu, s.nu);
    s.P.setZero(s.nx, s.nx);
    s.PA.setZero(s.nxn, s.nx);
    s.PB.setZero(s.nxn, s.nu);
    s.Y.setZero(s.nu, s.nx);
    s.SC.setZero(s.ng, s.nx);
    s.SD.setZero(s.ng, s.nu);
    s.ra.reserve(s.nxn), s.rb.reserve(s.nxn), s.cc.reserve(s.nx);
    s.Ac.setZero(s.nxn, s.nx);
    s.Bc.setZero(s.nxn, s.nu);
    s.Cc.setZero(s.ng, s.nx);
    s.Pg.setZero(s.nxn, s.nxn);
    s.Rg.setZero(s.nxn, s.nx);
    s.Pbb.setZero(s.nxn, s.nxn);
    s.PBc.setZero(s.nxn, s.nu);
    s.SCc.setZero(s.ng, s.nx);
    s.Tcc.setZero(s.nx, s.nx);
    s.Tuc.setZero(s.nu, s.nx);
    s.AcT.setZero(s.nx, s.nxn);
    s.BcT.setZero(s.nu, s.nxn);
    s.YTn.setZero(s.nx, s.nu);
    s.llt = Eigen::LLT<Eigen::MatrixXd>(s.nu);
    s.Lu.setZero(s.nu, s.nu);
    s.Lu_inv.setZero(s.nu);
  }
  llt0 = Eigen::LLT<Eigen::MatrixXd>(nx[0]);
  L0.setZero(nx[0], nx[0]);
  L0_inv.setZero(nx[0]);
  int capacity = 0;
  for (const Stage& s : st) capacity += s.nx + s.nu;
  fixed.clear();
  fixed.reserve(capacity);
}

// Copies the bounds (±∞ → mask 0) and soft flags; false if any datum is NaN or a matrix or
// gradient is non-finite. Also sets the residual scales max(1, ‖gradients‖∞) and
// max(1, ‖b, finite bounds‖∞).
bool RiccatiQpSolver::Workspace::Load(const StageQp& qp) {
  if (!AllFinite(qp.A) || !AllFinite(qp.B) || !AllFinite(qp.b) || !AllFinite(qp.Q) ||
      !AllFinite(qp.R) || !AllFinite(qp.S) || !AllFinite(qp.q) || !AllFinite(qp.r) ||
      !AllFinite(qp.C) || !AllFinite(qp.D) || !AllFinite(qp.soft_quadratic) ||
      !AllFinite(qp.soft_linear) || !NoNaN(qp.x_lo) || !NoNaN(qp.x_hi) || !NoNaN(qp.u_lo) ||
      !NoNaN(qp.u_hi) || !NoNaN(qp.g_lo) || !NoNaN(qp.g_hi))
    return false;
  num_ineq = 0;
  scale_d = scale_p = 1;
  fixed.clear();  // capacity reserved by Size()
  for (int k = 0; k <= qp.horizon; ++k) {
    Stage& s = st[k];
    scale_d = std::max({scale_d, InfNorm(qp.q[k]), InfNorm(qp.r[k]), InfNorm(qp.soft_linear[k])});
    if (k < qp.horizon) scale_p = std::max(scale_p, InfNorm(qp.b[k]));
    for (int i = 0; i < s.m; ++i) {
      double lo, hi;
      if (i < s.nx) {
        lo = qp.x_lo[k][i], hi = qp.x_hi[k][i];
      } else if (i < s.nx + s.nu) {
        lo = qp.u_lo[k][i - s.nx], hi = qp.u_hi[k][i - s.nx];
      } else {
        lo = qp.g_lo[k][i - s.nx - s.nu], hi = qp.g_hi[k][i - s.nx - s.nu];
      }
      s.has_lo[i] = lo > -kInf;
      s.has_hi[i] = hi < kInf;
      s.lo[i] = s.has_lo[i] ? lo : 0;
      s.hi[i] = s.has_hi[i] ? hi : 0;
      scale_p = std::max({scale_p, std::abs(s.lo[i]), std::abs(s.hi[i])});
      s.fixed[i] = i < s.nx + s.nu && lo == hi && std::isfinite(lo);
      s.fix_val[i] = s.fixed[i] > 0 ? lo : 0.0;
      s.fix_gamma[i] = !(s.fixed[i] > 0) ? 0.0
                       : std::max(1.0, std::abs(i < s.nx ? qp.Q[k](i, i)
                                                         : qp.R[k](i - s.nx, i - s.nx)));
      if (s.fixed[i] > 0) {
        s.has_lo[i] = s.has_hi[i] = 0;
        fixed.emplace_back(k, i);
      }
      num_ineq += static_cast<int>(s.has_lo[i] + s.has_hi[i]);
    }
    for (int j = 0; j < s.ng; ++j) {
      const int i = s.nx + s.nu + j;
      s.soft[j] = (qp.soft_quadratic[k][j] > 0 || qp.soft_linear[k][j] > 0) &&
                  (s.has_lo[i] > 0 || s.has_hi[i] > 0);
      num_ineq += static_cast<int>(s.soft[j]);
    }
    // Structural zeros (capacities reserved by Size()).
    s.ra.clear(), s.rb.clear(), s.cc.clear();
    if (k < qp.horizon) {
      const Eigen::MatrixXd &A = qp.A[k], &B = qp.B[k];
      // Row r is nonzero when Σ_c |M_rc| > 0 (summed column by column; v is scratch here).
      s.v = A.cwiseAbs().rowwise().sum();
      for (int r = 0; r < s.nxn; ++r)
        if (s.v[r] > 0) s.Ac.row(s.ra.size()) = A.row(r), s.ra.push_back(r);
      s.v = B.cwiseAbs().rowwise().sum();
      for (int r = 0; r < s.nxn; ++r)
        if (s.v[r] > 0) s.Bc.row(s.rb.size()) = B.row(r), s.rb.push_back(r);
      const int na = static_cast<int>(s.ra.size()), nb = static_cast<int>(s.rb.size());
      s.AcT.leftCols(na) = s.Ac.topRows(na).transpose();
      s.BcT.leftCols(nb) = s.Bc.topRows(nb).transpose();
    }
    for (int c = 0; c < s.nx; ++c)
      if ((qp.C[k].col(c).array() != 0).any())
        s.Cc.col(s.cc.size()) = qp.C[k].col(c), s.cc.push_back(c);
  }
  const int nf = static_cast<int>(fixed.size());
  for (Stage& s : st) {
    if (s.Zx.cols() != nf) s.Zx.setZero(s.nx, nf);
    if (s.Zu.cols() != nf) s.Zu.setZero(s.nu, nf);
  }
  if (schur.cols() != nf) {
    schur.setZero(nf, nf);
    llt_fixed = Eigen::LLT<Eigen::MatrixXd>(nf);
    Lf.setZero(nf, nf);
    Lf_inv.setZero(nf);
    fixed_rhs.setZero(nf);
    Z0.setZero(nx[0], nf);
  }
  return true;
}

// Primal iterate from the warm start (or 0), π = 0, slacks s = max(c, 1), λ = 1, ξ = λ_ξ = 1;
// with mu0 > 0 s = max(c, s_min), λ = mu0 / s, ξ = max(violation, s_min), λ_ξ = mu0 / ξ.
void RiccatiQpSolver::Workspace::Initialize(const StageQp& qp, const RiccatiQpSolution* warm,
                                            double mu0, double s_min) {
  const bool small = mu0 > 0;
  for (int k = 0; k <= qp.horizon; ++k) {
    Stage& s = st[k];
    if (warm) {
      s.x = warm->x[k];
      s.u = warm->u[k];
    } else {
      s.x.setZero();
      s.u.setZero();
    }
    s.pi.setZero();
    s.nu_fix.setZero();
    s.dnu.setZero();
    for (int i = 0; i < s.nx + s.nu; ++i) {
      if (s.fixed[i] == 0) continue;
      if (i < s.nx) s.x[i] = s.fix_val[i];
      else s.u[i - s.nx] = s.fix_val[i];
    }
    s.a.head(s.nx) = s.x;
    s.a.segment(s.nx, s.nu) = s.u;
    s.a.tail(s.ng).noalias() = qp.C[k] * s.x;
    s.a.tail(s.ng).noalias() += qp.D[k] * s.u;
    for (int j = 0; j < s.ng; ++j) {
      if (!small || s.soft[j] == 0) {
        s.xi[j] = s.soft[j];
        s.lam_xi[j] = s.soft[j];
        continue;
      }
      const int i = s.nx + s.nu + j;
      double viol = 0;
      if (s.has_lo[i] > 0) viol = std::max(viol, s.lo[i] - s.a[i]);
      if (s.has_hi[i] > 0) viol = std::max(viol, s.a[i] - s.hi[i]);
      s.xi[j] = std::max(viol, s_min);
      s.lam_xi[j] = mu0 / s.xi[j];
    }
    for (int i = 0; i < s.m; ++i) {
      const double xi = i >= s.nx + s.nu ? s.xi[i - s.nx - s.nu] : 0.0;
      s.s_lo[i] = s.has_lo[i] ? std::max(s.a[i] + xi - s.lo[i], s_min) : 1.0;
      s.s_hi[i] = s.has_hi[i] ? std::max(s.hi[i] + xi - s.a[i], s_min) : 1.0;
      s.lam_lo[i] = small ? s.has_lo[i] * mu0 / s.s_lo[i] : s.has_lo[i];
      s.lam_hi[i] = small ? s.has_hi[i] * mu0 / s.s_hi[i] : s.has_hi[i];
    }
  }
}

// Residuals of the KKT conditions with the Lagrangian
//   f + Σ π_kᵀ (A_k x_k + B_k u_k + b_k − x_{k+1}) − Σ λ_loᵀ (a + ξ − lo) − Σ λ_hiᵀ (hi + ξ − a)
//     − Σ λ_ξᵀ ξ,
// μ, the objective and the infeasibility certificate quantities (constraint part of the
// stationarity F = Eᵀπ − Gᵀλ and the gap λᵀh + πᵀb, see Infeasible()).
void RiccatiQpSolver::Workspace::Residuals(const StageQp& qp) {
  const int N = qp.horizon;
  double comp = 0;
  objective = res_stat = res_eq = res_rc = res_viol = 0;
  cert_res = cert_gap = dual_max = primal_max = 0;
  for (int k = 0; k <= N; ++k) {
    Stage& s = st[k];
    s.a.head(s.nx) = s.x;
    s.a.segment(s.nx, s.nu) = s.u;
    s.a.tail(s.ng).setZero();
    CX(qp, k, s.x, s.a.tail(s.ng));
    Mv(qp.D[k], s.u, s.a.tail(s.ng));
    if (k < N) {
      s.rdyn = qp.b[k] - st[k + 1].x;
      Mv(qp.A[k], s.x, s.rdyn);
      Mv(qp.B[k], s.u, s.rdyn);
      res_eq = std::max(res_eq, InfNorm(s.rdyn));
      cert_gap += s.pi.dot(qp.b[k]);
      dual_max = std::max(dual_max, InfNorm(s.pi));
    }
    // The rows as arrays, bound rows (no ξ) and general rows (+ξ) apart; then the fixed
    // components (no sides: has_lo = has_hi = 0, so their r_c is 0 above and λ = 0).
    const int nb = s.nx + s.nu;
    RowResiduals(&s, 0, nb, Eigen::ArrayXd::Zero(nb), &comp);
    RowResiduals(&s, nb, s.ng, s.xi.array(), &comp);
    for (int i = 0; i < nb; ++i) {
      if (s.fixed[i] == 0) continue;
      s.rc_lo[i] = s.a[i] - s.fix_val[i];
      res_eq = std::max(res_eq, std::abs(s.rc_lo[i]));
      s.lam_net[i] += s.nu_fix[i];
      cert_gap += s.nu_fix[i] * s.fix_val[i];
      dual_max = std::max(dual_max, std::abs(s.nu_fix[i]));
    }
    primal_max = std::max({primal_max, InfNorm(s.x), InfNorm(s.u)});
    // F = Eᵀπ − Gᵀλ_net per stage.
    s.fx = -s.lam_net.head(s.nx);
    CtV(qp, k, s.lam_net.tail(s.ng), s.fx, -1.0);
    s.fu = -s.lam_net.segment(s.nx, s.nu);
    Mtv(qp.D[k], s.lam_net.tail(s.ng), s.fu, -1.0);
    if (k < N) {
      AtV(qp, k, s.pi, s.fx);
      BtV(qp, k, s.pi, s.fu);
    }
    if (k > 0) s.fx -= st[k - 1].pi;
    // Gradient of f: [Q Sᵀ; S R] [x; u] + [q; r].
    s.rx.setZero();
    Mv(qp.Q[k], s.x, s.rx);
    Mtv(qp.S[k], s.u, s.rx);
    s.ru.setZero();
    Mv(qp.R[k], s.u, s.ru);
    Mv(qp.S[k], s.x, s.ru);
    objective += 0.5 * (s.x.dot(s.rx) + s.u.dot(s.ru)) + qp.q[k].dot(s.x) + qp.r[k].dot(s.u);
    s.rx += qp.q[k] + s.fx;
    s.ru += qp.r[k] + s.fu;
    cert_res = std::max({cert_res, InfNorm(s.fx), InfNorm(s.fu)});
    res_stat = std::max({res_stat, InfNorm(s.rx), InfNorm(s.ru)});
    for (int j = 0; j < s.ng; ++j) {
      if (!s.soft[j]) continue;
      const int i = s.nx + s.nu + j;
      const double Z = qp.soft_quadratic[k][j], z = qp.soft_linear[k][j], xi = s.xi[j];
      const double f_xi = -s.lam_lo[i] - s.lam_hi[i] - s.lam_xi[j];
      s.rxi[j] = Z * xi + z + f_xi;
      objective += (0.5 * Z * xi + z) * xi;
      comp += xi * s.lam_xi[j];
      cert_res = std::max(cert_res, std::abs(f_xi));
      res_stat = std::max(res_stat, std::abs(s.rxi[j]));
      dual_max = std::max(dual_max, s.lam_xi[j]);
    }
  }
  mu = num_ineq > 0 ? comp / num_ineq : 0.0;
}

// Infeasibility test (Farkas certificate): for the hard constraint set {E y = −b, G y ≥ h}
// any (π, λ ≥ 0) satisfies 0 = yᵀ(Gᵀλ − Eᵀπ) ≥ λᵀh + πᵀb for a feasible y, so
// ‖Eᵀπ − Gᵀλ‖∞ · ‖y‖₁ ≥ λᵀh + πᵀb. On an infeasible problem the IPM multipliers diverge and
// their direction approaches such a certificate. We declare infeasibility when the multipliers
// are large (> 1e6 · max(1, ‖gradients‖)) and a feasible point would need a 1-norm beyond
// 1e3 · max(1, current iterate, data) to satisfy the inequality. (Soft rows cannot enter a
// certificate: their ξ column forces λ_lo = λ_hi = λ_ξ = 0.)
bool RiccatiQpSolver::Workspace::Infeasible() const {
  if (dual_max <= kDualBlowUp * scale_d || cert_gap <= 0) return false;
  const double reach = kCertificateMargin * std::max({1.0, primal_max, scale_p});
  return cert_res * reach < cert_gap;
}

// Stage k's terms Gᵀ Σ G (the general rows' part) and [A B]ᵀ P_{k+1} [A B] added to H_xx (in P),
// H_ux, H_uu by Eigen's products (RiccatiQpOptions::small_kernels off: the kernels before issue 29's
// second round, kept for comparison).
void RiccatiQpSolver::Workspace::FactorTermsEigen(const StageQp& qp, int k) {
  Stage& s = st[k];
  if (s.ng > 0) {
    const int nc = static_cast<int>(s.cc.size());
    if (nc == s.nx) {
      s.SC = s.sig.tail(s.ng).asDiagonal() * qp.C[k];
      s.P.noalias() += qp.C[k].transpose() * s.SC;
      s.Hux.noalias() += qp.D[k].transpose() * s.SC;
    } else if (nc > 0) {  // Cᵀ Σ C and Dᵀ Σ C on C's nonzero columns only
      auto Cc = s.Cc.leftCols(nc);
      auto SCc = s.SCc.leftCols(nc);
      auto Tcc = s.Tcc.topLeftCorner(nc, nc);
      auto Tuc = s.Tuc.leftCols(nc);
      SCc = s.sig.tail(s.ng).asDiagonal() * Cc;
      Tcc.noalias() = Cc.transpose() * SCc;
      Tuc.noalias() = qp.D[k].transpose() * SCc;
      for (int b = 0; b < nc; ++b) {
        for (int a = 0; a < nc; ++a) s.P(s.cc[a], s.cc[b]) += Tcc(a, b);
        s.Hux.col(s.cc[b]) += Tuc.col(b);
      }
    }
    s.SD = s.sig.tail(s.ng).asDiagonal() * qp.D[k];
    s.Huu.noalias() += qp.D[k].transpose() * s.SD;
  }
  if (k < qp.horizon) {
    // Aᵀ P' A, Bᵀ P' A, Bᵀ P' B on the nonzero rows of A and B only.
    const Eigen::MatrixXd& Pn = st[k + 1].P;
    const int na = static_cast<int>(s.ra.size()), nb = static_cast<int>(s.rb.size());
    if (na == s.nxn) {
      s.PA.noalias() = Pn * qp.A[k];
      s.P.noalias() += qp.A[k].transpose() * s.PA;
    } else if (na > 0) {
      for (int c = 0; c < na; ++c) s.Pg.col(c) = Pn.col(s.ra[c]);
      s.PA.noalias() = s.Pg.leftCols(na) * s.Ac.topRows(na);
      for (int c = 0; c < na; ++c) s.Rg.row(c) = s.PA.row(s.ra[c]);
      s.P.noalias() += s.Ac.topRows(na).transpose() * s.Rg.topRows(na);
    } else {
      s.PA.setZero();
    }
    if (nb == s.nxn) {
      s.PB.noalias() = Pn * qp.B[k];
      s.Hux.noalias() += qp.B[k].transpose() * s.PA;
      s.Huu.noalias() += qp.B[k].transpose() * s.PB;
    } else if (nb > 0) {
      auto Bc = s.Bc.topRows(nb);
      for (int c = 0; c < nb; ++c) s.Rg.row(c) = s.PA.row(s.rb[c]);
      s.Hux.noalias() += Bc.transpose() * s.Rg.topRows(nb);
      for (int b = 0; b < nb; ++b)
        for (int a = 0; a < nb; ++a) s.Pbb(a, b) = Pn(s.rb[a], s.rb[b]);
      s.PBc.topRows(nb).noalias() = s.Pbb.topLeftCorner(nb, nb) * Bc;
      s.Huu.noalias() += Bc.transpose() * s.PBc.topRows(nb);
    }
  }
}

// The same terms by stage_kernels.h: Cᵀ Σ C, Dᵀ Σ C, Dᵀ Σ D as dot products of C's nonzero
// columns and D's columns, and with A's and B's nonzero rows only
//   PA = P' A = P'(:, ra) A(ra, :), H_xx += A(ra, :)ᵀ PA(ra, :), H_ux += B(rb, :)ᵀ PA(rb, :),
//   PB = P'(:, rb) B(rb, :), H_uu += B(rb, :)ᵀ PB(rb, :).
void RiccatiQpSolver::Workspace::FactorTermsSmall(const StageQp& qp, int k) {
  Stage& s = st[k];
  if (s.ng > 0) {
    const Eigen::MatrixXd& D = qp.D[k];
    const auto sig = s.sig.tail(s.ng);
    const int nc = static_cast<int>(s.cc.size());
    auto SCc = s.SCc.leftCols(nc);
    SCc = sig.asDiagonal() * s.Cc.leftCols(nc);
    s.SD = sig.asDiagonal() * D;
    for (int b = 0; b < nc; ++b) {
      for (int a = 0; a < nc; ++a) s.P(s.cc[a], s.cc[b]) += s.Cc.col(a).dot(SCc.col(b));
      for (int i = 0; i < s.nu; ++i) s.Hux(i, s.cc[b]) += D.col(i).dot(SCc.col(b));
    }
    for (int j = 0; j < s.nu; ++j)
      for (int i = 0; i < s.nu; ++i) s.Huu(i, j) += D.col(i).dot(s.SD.col(j));
  }
  if (k == qp.horizon) return;
  using stage_kernels::AddProduct;
  const Eigen::MatrixXd& Pn = st[k + 1].P;
  const int na = static_cast<int>(s.ra.size()), nb = static_cast<int>(s.rb.size());
  const int nxn = s.nxn, nx = s.nx, nu = s.nu;
  s.PA.setZero();
  AddProduct<true, false>(nxn, s.PA.data(), nxn, Pn.data(), nxn, s.ra.data(), s.Ac.data(),
                          static_cast<int>(s.Ac.rows()), nullptr, na, nx);
  // H_xx's lower triangle (Factor symmetrises P after its − YᵀY, also lower only)
  stage_kernels::AddSymmetricProductLower<false, true>(nx, s.P.data(), nx, s.AcT.data(), nx,
                                                       nullptr, s.PA.data(), nxn, s.ra.data(),
                                                       na);
  AddProduct<false, true>(nu, s.Hux.data(), nu, s.BcT.data(), nu, nullptr, s.PA.data(), nxn,
                          s.rb.data(), nb, nx);
  s.PB.setZero();
  AddProduct<true, false>(nxn, s.PB.data(), nxn, Pn.data(), nxn, s.rb.data(), s.Bc.data(),
                          static_cast<int>(s.Bc.rows()), nullptr, nb, nu);
  AddProduct<false, true>(nu, s.Huu.data(), nu, s.BcT.data(), nu, nullptr, s.PB.data(), nxn,
                          s.rb.data(), nb, nu);
}

// Σ = λ/s per side, condensed per row into Σ_a (eliminating ξ of soft rows), then the stage
// Hessians [Q Sᵀ; S R] + Gᵀ diag(Σ_a) G and the backward Riccati factorisation:
//   H_xx = Q̄ + AᵀP'A, H_ux = S̄ + BᵀP'A, H_uu = R̄ + BᵀP'B = L Lᵀ,
//   Y = L⁻¹ H_ux, P = H_xx − YᵀY
// (H_xx accumulated in P itself; the input factor by stage_kernels::Cholesky with
// small_kernels, else Eigen's LLT).
bool RiccatiQpSolver::Workspace::Factor(const StageQp& qp, double regularization) {
  for (int k = qp.horizon; k >= 0; --k) {
    Stage& s = st[k];
    // Per row (as arrays; the soft rows' elimination after).
    s.inv_lo = s.has_lo.cwiseQuotient(s.s_lo);
    s.inv_hi = s.has_hi.cwiseQuotient(s.s_hi);
    s.sig = (s.inv_lo.array() * s.lam_lo.array() + s.inv_hi.array() * s.lam_hi.array() +
             s.fix_gamma.array())
                .matrix();
    for (int j = 0; j < s.ng; ++j) {
      if (!s.soft[j]) continue;
      const int i = s.nx + s.nu + j;
      const double sl = s.inv_lo[i] * s.lam_lo[i];
      const double sh = s.inv_hi[i] * s.lam_hi[i];
      s.W[j] = qp.soft_quadratic[k][j] + sl + sh + s.lam_xi[j] / s.xi[j];
      s.d[j] = sl - sh;
      s.sig[i] -= s.d[j] * s.d[j] / s.W[j];
    }
    s.P = qp.Q[k];
    s.P.diagonal() += s.sig.head(s.nx);
    s.Hux = qp.S[k];
    s.Huu = qp.R[k];
    s.Huu.diagonal() += s.sig.segment(s.nx, s.nu);
    if (small_kernels) {
      FactorTermsSmall(qp, k);
    } else {
      FactorTermsEigen(qp, k);
    }
    if (!(small_kernels ? FactorSpdSmall(&s.Huu, &s.Lu, &s.Lu_inv, regularization)
                        : FactorSpd(&s.Huu, &s.llt, regularization)))
      return false;
    if (s.nu > 0) {
      s.Y = s.Hux;
      SolveL(s, s.Y);
      if (small_kernels) {
        s.YTn = -s.Y.transpose();
        stage_kernels::AddSymmetricProductLower<false, false>(
            s.nx, s.P.data(), s.nx, s.YTn.data(), s.nx, nullptr, s.Y.data(), s.nu, nullptr, s.nu);
      } else {
        s.P.noalias() -= s.Y.transpose() * s.Y;
      }
    }
    const bool finite = small_kernels && k < qp.horizon
                            ? stage_kernels::SymmetrizeFromLower(s.nx, s.P.data(), s.nx)
                            : Finite(s.P);
    if (!finite) return false;
  }
  st[0].Hxx = st[0].P;  // factor a copy of P_0 (Hxx is scratch: H_xx is accumulated in P)
  const bool p0 = small_kernels ? FactorSpdSmall(&st[0].Hxx, &L0, &L0_inv, regularization)
                                : FactorSpd(&st[0].Hxx, &llt0, regularization);
  return p0 && FactorFixed(qp);
}

// The Schur complement S = E M⁻¹ Eᵀ of the fixed components' equalities (symmetric positive
// definite when M is on the dynamics' null space), factored, from the backward pass alone: for a
// right-hand side r (dynamics residual 0) the Riccati recursion gives
//   rᵀ M⁻¹ r = Σ_k l_kᵀ l_k + p_0ᵀ P_0⁻¹ p_0   (l_k = L_k⁻¹ h_u,k, p_k the cost-to-go gradient),
// so with the responses to r = −e_j, S = Σ_k Zu_kᵀ Zu_k + Zx_0ᵀ P_0⁻¹ Zx_0. The responses'
// rollout (Δx, Δu per unit Δν) is not formed: CorrectFixed adds Zx_0 Δν, Zu_k Δν to p_0, l_k
// and rolls out once more.
bool RiccatiQpSolver::Workspace::FactorFixed(const StageQp& qp) {
  const int nf = static_cast<int>(fixed.size());
  if (nf == 0) return true;
  // All nf responses in one backward pass (SolvePrimal's, with every other right-hand side 0,
  // so ρ = 0 and r_dyn = 0), column j for the right-hand side −e_j: Zx_k holds p_k, Zu_k the
  // l_k.
  const int N = qp.horizon;
  schur.setZero();
  for (int k = N; k >= 0; --k) {
    Stage& s = st[k];
    s.Zx.setZero();
    s.Zu.setZero();
    for (int j = 0; j < nf; ++j) {
      const auto [kj, i] = fixed[j];
      if (kj != k) continue;
      (i < s.nx ? s.Zx(i, j) : s.Zu(i - s.nx, j)) = -1.0;
    }
    if (k < N) {
      if (small_kernels) {  // Aᵀ Z', Bᵀ Z' on the nonzero rows
        const Eigen::MatrixXd& Zn = st[k + 1].Zx;
        stage_kernels::AddProduct<false, true>(s.nx, s.Zx.data(), s.nx, s.AcT.data(), s.nx,
                                               nullptr, Zn.data(), s.nxn, s.ra.data(),
                                               static_cast<int>(s.ra.size()), nf);
        stage_kernels::AddProduct<false, true>(s.nu, s.Zu.data(), s.nu, s.BcT.data(), s.nu,
                                               nullptr, Zn.data(), s.nxn, s.rb.data(),
                                               static_cast<int>(s.rb.size()), nf);
      } else {
        s.Zx.noalias() += qp.A[k].transpose() * st[k + 1].Zx;
        s.Zu.noalias() += qp.B[k].transpose() * st[k + 1].Zx;
      }
    }
    if (s.nu > 0) {
      SolveL(s, s.Zu);
      if (small_kernels)  // YTn = −Yᵀ
        stage_kernels::AddProduct<false, false>(s.nx, s.Zx.data(), s.nx, s.YTn.data(), s.nx,
                                                nullptr, s.Zu.data(), s.nu, nullptr, s.nu, nf);
      else
        s.Zx.noalias() -= s.Y.transpose() * s.Zu;
      schur.noalias() += s.Zu.transpose() * s.Zu;
    }
  }
  if (st[0].nx > 0) {
    Z0 = st[0].Zx;
    if (small_kernels) {  // Zxᵀ P_0⁻¹ Zx = (L_0⁻¹ Zx)ᵀ (L_0⁻¹ Zx)
      stage_kernels::LowerSolve(st[0].nx, L0.data(), st[0].nx, L0_inv.data(), Z0.data(),
                                st[0].nx, nf);
      schur.noalias() += Z0.transpose() * Z0;
    } else {
      llt0.solveInPlace(Z0);
      schur.noalias() += st[0].Zx.transpose() * Z0;
    }
  }
  // Symmetric in exact arithmetic; use the mean of both triangles.
  for (int l = 0; l < nf; ++l)
    for (int j = 0; j < l; ++j) schur(l, j) = schur(j, l) = 0.5 * (schur(l, j) + schur(j, l));
  if (small_kernels) {
    if (!stage_kernels::Cholesky(nf, schur.data(), nf, Lf.data(), nf, Lf_inv.data()))
      return false;
    for (int j = 0; j < nf; ++j)
      if (!std::isfinite(Lf(j, j))) return false;
    return true;
  }
  llt_fixed.compute(schur);
  return llt_fixed.info() == Eigen::Success && llt_fixed.matrixLLT().diagonal().allFinite() &&
         llt_fixed.matrixLLT().diagonal().minCoeff() > 0;
}

// One Newton step for the right-hand sides rs (complementarity) with the factorisation of
// Factor(): ρ per row, backward pass for p, forward rollout for (Δx, Δu, Δπ), then the row
// steps Δξ = −(d Δa + w)/W, Δs = Δc + r_c, Δλ = −(r_s + λ Δs)/s.
void RiccatiQpSolver::Workspace::SolveNewton(const StageQp& qp) {
  SolvePrimal(qp);
  CorrectFixed(qp);
  RowSteps(qp);
}

// The Newton step's primal part (Δx, Δu) with Δν = 0: the backward pass and the rollout.
void RiccatiQpSolver::Workspace::SolvePrimal(const StageQp& qp) {
  const int N = qp.horizon;
  for (int k = N; k >= 0; --k) {
    Stage& s = st[k];
    s.rho = (s.inv_lo.array() * (s.rs_lo.array() + s.lam_lo.array() * s.rc_lo.array()) -
             s.inv_hi.array() * (s.rs_hi.array() + s.lam_hi.array() * s.rc_hi.array()) +
             s.fix_gamma.array() * s.rc_lo.array())
                .matrix();
    for (int j = 0; j < s.ng; ++j) {
      if (!s.soft[j]) continue;
      const int i = s.nx + s.nu + j;
      const double rl = s.inv_lo[i] * (s.rs_lo[i] + s.lam_lo[i] * s.rc_lo[i]);
      const double rh = s.inv_hi[i] * (s.rs_hi[i] + s.lam_hi[i] * s.rc_hi[i]);
      s.w[j] = s.rxi[j] + rl + rh + s.rs_xi[j] / s.xi[j];
      s.rho[i] -= s.d[j] * s.w[j] / s.W[j];
    }
    s.hx = s.rx + s.rho.head(s.nx);
    CtV(qp, k, s.rho.tail(s.ng), s.hx);
    s.hu = s.ru + s.rho.segment(s.nx, s.nu);
    Mtv(qp.D[k], s.rho.tail(s.ng), s.hu);
    if (k < N) {
      s.v = st[k + 1].p;
      Mv(st[k + 1].P, s.rdyn, s.v);  // dynamics step: x'+Δx' = A Δx + B Δu + r_dyn
      AtV(qp, k, s.v, s.hx);
      BtV(qp, k, s.v, s.hu);
    }
    s.p = s.hx;
    if (s.nu > 0) {
      s.l = s.hu;
      SolveL(s, s.l);
      if (small_kernels) Mv(s.YTn, s.l, s.p);  // YTn = −Yᵀ
      else s.p.noalias() -= s.Y.transpose() * s.l;
    }
  }
  Rollout(qp);
}

// The forward rollout of the backward pass's p_0 and l_k: Δx_0 = −P_0⁻¹ p_0,
// Δu_k = −L_kᵀ⁻¹ (l_k + Y_k Δx_k), Δx_{k+1} = A Δx + B Δu + r_dyn.
void RiccatiQpSolver::Workspace::Rollout(const StageQp& qp) {
  const int N = qp.horizon;
  st[0].dx = -st[0].p;
  if (st[0].nx > 0) {
    if (small_kernels) {
      const int n0 = st[0].nx;
      stage_kernels::LowerSolve(n0, L0.data(), n0, L0_inv.data(), st[0].dx.data(), n0, 1);
      stage_kernels::UpperSolve(n0, L0.data(), n0, L0_inv.data(), st[0].dx.data());
    } else {
      llt0.solveInPlace(st[0].dx);
    }
  }
  for (int k = 0; k <= N; ++k) {
    Stage& s = st[k];
    if (s.nu > 0) {
      s.du = -s.l;
      Mv(s.Y, s.dx, s.du, -1.0);
      SolveLt(s, s.du);
    }
    if (k < N) {
      Stage& n = st[k + 1];
      n.dx = s.rdyn;
      Mv(qp.A[k], s.dx, n.dx);
      Mv(qp.B[k], s.du, n.dx);
    }
  }
}

// The fixed components' multiplier step: the primal step is affine in Δν,
// Δy = Δy₀ + M⁻¹ Eᵀ Δν, and the equalities a_F + Δa_F = v_F give S Δν = −r_F − Δa_F,₀; the
// step with it is the rollout of p_0 + Zx_0 Δν and l_k + Zu_k Δν.
void RiccatiQpSolver::Workspace::CorrectFixed(const StageQp& qp) {
  const int nf = static_cast<int>(fixed.size());
  if (nf == 0) return;
  for (int j = 0; j < nf; ++j) {
    const auto [k, i] = fixed[j];
    const Stage& s = st[k];
    fixed_rhs[j] = -s.rc_lo[i] - (i < s.nx ? s.dx[i] : s.du[i - s.nx]);
  }
  if (small_kernels) {
    stage_kernels::LowerSolve(nf, Lf.data(), nf, Lf_inv.data(), fixed_rhs.data(), nf, 1);
    stage_kernels::UpperSolve(nf, Lf.data(), nf, Lf_inv.data(), fixed_rhs.data());
  } else {
    llt_fixed.solveInPlace(fixed_rhs);
  }
  Mv(st[0].Zx, fixed_rhs, st[0].p);
  for (Stage& s : st)
    if (s.nu > 0) Mv(s.Zu, fixed_rhs, s.l);
  Rollout(qp);
  for (int j = 0; j < nf; ++j) st[fixed[j].first].dnu[fixed[j].second] = fixed_rhs[j];
}

// The row steps from (Δx, Δu) and the right-hand sides, then Δπ.
void RiccatiQpSolver::Workspace::RowSteps(const StageQp& qp) {
  const int N = qp.horizon;
  for (int k = 0; k <= N; ++k) {
    Stage& s = st[k];
    s.da.head(s.nx) = s.dx;
    s.da.segment(s.nx, s.nu) = s.du;
    s.da.tail(s.ng).setZero();
    CX(qp, k, s.dx, s.da.tail(s.ng));
    Mv(qp.D[k], s.du, s.da.tail(s.ng));
    const int nb = s.nx + s.nu;  // bound rows (no ξ), as arrays; then the general rows
    s.ds_lo.head(nb) =
        (s.has_lo.head(nb).array() * (s.da.head(nb).array() + s.rc_lo.head(nb).array())).matrix();
    s.ds_hi.head(nb) =
        (s.has_hi.head(nb).array() * (-s.da.head(nb).array() + s.rc_hi.head(nb).array()))
            .matrix();
    for (int j = 0; j < s.ng; ++j) {
      const int i = nb + j;
      double dxi = 0;
      if (s.soft[j]) {
        dxi = -(s.d[j] * s.da[i] + s.w[j]) / s.W[j];
        s.dxi[j] = dxi;
        s.dlam_xi[j] = -(s.rs_xi[j] + s.lam_xi[j] * dxi) / s.xi[j];
      }
      s.ds_lo[i] = s.has_lo[i] * (s.da[i] + dxi + s.rc_lo[i]);
      s.ds_hi[i] = s.has_hi[i] * (-s.da[i] + dxi + s.rc_hi[i]);
    }
    s.dlam_lo = (-s.inv_lo.array() * (s.rs_lo.array() + s.lam_lo.array() * s.ds_lo.array()))
                    .matrix();
    s.dlam_hi = (-s.inv_hi.array() * (s.rs_hi.array() + s.lam_hi.array() * s.ds_hi.array()))
                    .matrix();
  }
  // Δπ_{k−1} from the linearised x_k stationarity with the original Hessian and the Δλ just
  // computed, rather than P_k Δx_k + p_k: the latter multiplies the barrier terms Σ = λ/s
  // (→ ∞ on active rows) by Δx and loses the stationarity to rounding as μ → 0.
  for (int k = N; k >= 1; --k) {
    Stage& s = st[k];
    s.rho = s.dlam_lo - s.dlam_hi + s.dnu;  // Δλ_net (ρ is free after the backward pass)
    s.hx = s.rx - s.rho.head(s.nx);
    CtV(qp, k, s.rho.tail(s.ng), s.hx, -1.0);
    Mv(qp.Q[k], s.dx, s.hx);
    Mtv(qp.S[k], s.du, s.hx);
    if (k < N) AtV(qp, k, s.dpi, s.hx);
    st[k - 1].dpi = s.hx;
  }
}

// Residual of the linearised stationarity (the only Newton equations not met by construction:
// dynamics, c − s and complementarity are solved exactly per row) at the current step, into
// alt.rx, alt.ru, alt.rxi; returns its ∞-norm.
//
// fresh: the step is RowSteps' own (no correction added since), whose Δπ_{k−1} is the x_k row
// of this residual computed by the same operations in the same order, so that row is exactly 0
// for k ≥ 1 and is not recomputed.
double RiccatiQpSolver::Workspace::NewtonResidual(const StageQp& qp, bool fresh) {
  double e = 0;
  for (int k = 0; k <= qp.horizon; ++k) {
    Stage& s = st[k];
    const bool x_rows = !fresh || k == 0;
    s.rho = s.dlam_lo - s.dlam_hi + s.dnu;
    if (x_rows) {
      s.alt.rx = s.rx - s.rho.head(s.nx);
      CtV(qp, k, s.rho.tail(s.ng), s.alt.rx, -1.0);
      Mv(qp.Q[k], s.dx, s.alt.rx);
      Mtv(qp.S[k], s.du, s.alt.rx);
      if (k < qp.horizon) AtV(qp, k, s.dpi, s.alt.rx);
      if (k > 0) s.alt.rx -= st[k - 1].dpi;
    } else {
      s.alt.rx.setZero();
    }
    s.alt.ru = s.ru - s.rho.segment(s.nx, s.nu);
    Mtv(qp.D[k], s.rho.tail(s.ng), s.alt.ru, -1.0);
    Mv(qp.R[k], s.du, s.alt.ru);
    Mv(qp.S[k], s.dx, s.alt.ru);
    if (k < qp.horizon) BtV(qp, k, s.dpi, s.alt.ru);
    for (int j = 0; j < s.ng; ++j) {
      const int i = s.nx + s.nu + j;
      s.alt.rxi[j] = s.soft[j] * (s.rxi[j] + qp.soft_quadratic[k][j] * s.dxi[j] -
                                  s.dlam_lo[i] - s.dlam_hi[i] - s.dlam_xi[j]);
    }
    e = std::max({e, InfNorm(s.alt.rx), InfNorm(s.alt.ru), InfNorm(s.alt.rxi)});
  }
  return e;
}

// Iterative refinement of the Newton step with the same factorisation: while the linearised
// stationarity residual exceeds threshold, solve for the correction of that residual and add
// it. Needed near the solution, where Σ = λ/s of active rows reaches 1/μ and the Riccati
// matrices lose the O(1) part of their spectrum to cancellation.
void RiccatiQpSolver::Workspace::Refine(const StageQp& qp, double threshold) {
  constexpr int kMaxRefinementSteps = 3;
  for (int r = 0; r < kMaxRefinementSteps && NewtonResidual(qp, r == 0) > threshold; ++r) {
    for (Stage& s : st) {
      s.saved.dx = s.dx, s.saved.du = s.du, s.saved.dpi = s.dpi;
      s.saved.ds_lo = s.ds_lo, s.saved.ds_hi = s.ds_hi, s.saved.dlam_lo = s.dlam_lo;
      s.saved.dlam_hi = s.dlam_hi, s.saved.dxi = s.dxi, s.saved.dlam_xi = s.dlam_xi;
      s.saved.dnu = s.dnu;
      s.SwapRhs();
    }
    SolveNewton(qp);
    for (Stage& s : st) {
      s.SwapRhs();
      s.dx += s.saved.dx, s.du += s.saved.du, s.dpi += s.saved.dpi;
      s.ds_lo += s.saved.ds_lo, s.ds_hi += s.saved.ds_hi, s.dlam_lo += s.saved.dlam_lo;
      s.dlam_hi += s.saved.dlam_hi, s.dxi += s.saved.dxi, s.dlam_xi += s.saved.dlam_xi;
      s.dnu += s.saved.dnu;
    }
  }
}

// The largest step α keeping s, λ, ξ, λ_ξ ≥ 0 (∞ if no component decreases).
double RiccatiQpSolver::Workspace::MaxStep() const {
  double alpha = kInf;
  auto limit = [&alpha](double v, double dv) {
    if (dv < 0) alpha = std::min(alpha, -v / dv);
  };
  for (const Stage& s : st) {
    for (int i = 0; i < s.m; ++i) {
      limit(s.s_lo[i], s.ds_lo[i]);
      limit(s.s_hi[i], s.ds_hi[i]);
      limit(s.lam_lo[i], s.dlam_lo[i]);
      limit(s.lam_hi[i], s.dlam_hi[i]);
    }
    for (int j = 0; j < s.ng; ++j) {
      if (!s.soft[j]) continue;
      limit(s.xi[j], s.dxi[j]);
      limit(s.lam_xi[j], s.dlam_xi[j]);
    }
  }
  return alpha;
}

void RiccatiQpSolver::Workspace::Update(double alpha) {
  for (Stage& s : st) {
    s.x += alpha * s.dx;
    s.u += alpha * s.du;
    s.pi += alpha * s.dpi;
    s.nu_fix += alpha * s.dnu;
    s.s_lo += alpha * s.ds_lo;
    s.s_hi += alpha * s.ds_hi;
    s.lam_lo += alpha * s.dlam_lo;
    s.lam_hi += alpha * s.dlam_hi;
    for (int j = 0; j < s.ng; ++j) {
      if (!s.soft[j]) continue;
      s.xi[j] += alpha * s.dxi[j];
      s.lam_xi[j] += alpha * s.dlam_xi[j];
    }
  }
}

// Active-set polish of a converged iterate. The guess: a side is active when λ > s, both sides
// of lo = hi are; a soft row keeps ξ as a free variable when ξ > λ_ξ and one of its sides is
// active, otherwise ξ = 0 (the row becomes hard, λ_ξ = z − λ_lo − λ_hi afterwards). The
// equality-constrained QP on that guess,
//   min f  s.t. dynamics, active sides a + ξ = bound, inactive sides dropped,
// is solved by the IPM's own Riccati Newton step with the barrier weights replaced: Σ = 1/δ on
// an active side (λ coefficient 1, slack δ, right-hand side r_s = 0 and r_c = the side's value
// c), Σ = 0 on an inactive one (λ = 0). That is the regularised KKT system
//   H Δy + Eᵀ Δπ − G_Aᵀ Δλ = −r_stat,  E Δy = −r_dyn,  G_A Δy + δ Δλ = −c_A,
// factored once; its O(δ) error (c_A = −δ Δλ after one step) and the rounding of the 1/δ
// terms are removed by iterative refinement on the exact KKT residuals with that factorisation
// (each step reduces them by ~δ‖(G_A H⁻¹ G_Aᵀ)⁻¹‖ + ε/δ, a few steps reach rounding level).
// Accepted only as a KKT point of the full QP: every bound and row met to kPolishFeasibility,
// the dynamics too, stationarity within the IPM tolerance, active multipliers (and λ_ξ of the
// dropped slacks) ≥ −kPolishDual, and the objective not above the IPM's (up to what the IPM's
// own infeasibility can gain). True: the polished iterate is in x, u, π, λ, ξ with its
// residuals, objective and μ; false: the workspace iterate is garbage (the caller keeps a copy).
bool RiccatiQpSolver::Workspace::Polish(const StageQp& qp, double tolerance,
                                        double regularization, bool refactor) {
  const int N = qp.horizon;
  auto is_soft = [&](int k, int j) {
    const Stage& s = st[k];
    const int i = s.nx + s.nu + j;
    return (qp.soft_quadratic[k][j] > 0 || qp.soft_linear[k][j] > 0) &&
           (s.has_lo[i] > 0 || s.has_hi[i] > 0);
  };
  auto reject = [&]() {
    for (int k = 0; k <= N; ++k)
      for (int j = 0; j < st[k].ng; ++j) st[k].soft[j] = is_soft(k, j);
    return false;
  };
  // The IPM's objective and what an infeasibility of its iterate can gain at first order.
  const double objective_ipm = objective;
  int num_rows = num_ineq;
  for (const Stage& s : st) num_rows += s.nxn;
  const double allowance = 1e-12 * std::max(1.0, std::abs(objective)) +
                           10.0 * std::max(1.0, dual_max) * (res_viol + res_eq) * num_rows;
  const double delta = kPolishDelta;
  for (Stage& s : st) {
    for (int i = 0; i < s.m; ++i) {
      const int j = i - s.nx - s.nu;
      bool act_lo, act_hi, free_xi;
      GuessActive(s, i, &act_lo, &act_hi, &free_xi);
      if (j >= 0) {
        if (!free_xi) s.soft[j] = 0, s.xi[j] = 0;
        s.lam_xi[j] = 0;
      }
      s.pc_lo[i] = act_lo, s.pc_hi[i] = act_hi;
      if (!act_lo) s.lam_lo[i] = 0;
      if (!act_hi) s.lam_hi[i] = 0;
      s.s_lo[i] = act_lo ? delta : 1.0;
      s.s_hi[i] = act_hi ? delta : 1.0;
    }
    s.rs_lo.setZero(), s.rs_hi.setZero(), s.rs_xi.setZero();
  }
  // Regularised only if the plain factorisation fails: a near-singular but exact factor is a
  // better preconditioner for the refinement than a shifted one. Without refactor (a guess with
  // no active side) the IPM's last factorisation is that preconditioner: it is this equality
  // QP's matrix plus the inactive sides' barrier terms Σ = λ/s (of order μ), and the Newton
  // solves below take the polish's coefficients (λ coefficient 0 on every side) with its 1/s.
  if (refactor) {
    SwapPolishCoefficients();
    const bool factored = Factor(qp, 0.0) || Factor(qp, regularization);
    SwapPolishCoefficients();
    if (!factored) return reject();
  }
  // Refinement on the exact KKT residuals: stationarity and dynamics (Residuals(), with the
  // true multipliers) and the active sides' values.
  double previous = kInf;
  for (int r = 0;; ++r) {
    Residuals(qp);
    double c_max = 0;
    for (Stage& s : st)
      for (int i = 0; i < s.m; ++i) {
        const int j = i - s.nx - s.nu;
        const double xi = j >= 0 ? s.xi[j] : 0.0;
        s.rc_lo[i] = s.pc_lo[i] > 0   ? s.a[i] + xi - s.lo[i]
                     : s.fixed[i] > 0 ? s.a[i] - s.fix_val[i]
                                      : 0.0;
        s.rc_hi[i] = s.pc_hi[i] > 0 ? s.hi[i] + xi - s.a[i] : 0.0;
        c_max = std::max({c_max, std::abs(s.rc_lo[i]), std::abs(s.rc_hi[i])});
      }
    const double kkt = std::max({res_stat / scale_d, res_eq / scale_p, c_max / scale_p});
    if (!std::isfinite(kkt)) return reject();
    if (r == kPolishSteps || kkt <= 1e-15 || kkt > 0.5 * previous) break;
    previous = kkt;
    SwapPolishCoefficients();
    SolveNewton(qp);
    SwapPolishCoefficients();
    for (Stage& s : st) {
      s.x += s.dx, s.u += s.du, s.pi += s.dpi, s.nu_fix += s.dnu;
      s.lam_lo += s.dlam_lo, s.lam_hi += s.dlam_hi;  // 0 on inactive sides
      for (int j = 0; j < s.ng; ++j)
        if (s.soft[j] > 0) s.xi[j] += s.dxi[j];
    }
  }
  // Acceptance (res_viol covers every side with ξ = 0 on the dropped slacks).
  const double feas = kPolishFeasibility * scale_p, dual = kPolishDual * scale_d;
  if (!(res_viol <= feas && res_eq <= feas &&
        res_stat <= std::min(tolerance, kPolishStationarity) * scale_d &&
        objective <= objective_ipm + allowance))
    return reject();
  for (int k = 0; k <= N; ++k) {
    Stage& s = st[k];
    for (int i = 0; i < s.m; ++i) {
      const int j = i - s.nx - s.nu;
      const bool equality = s.has_lo[i] > 0 && s.has_hi[i] > 0 && s.lo[i] == s.hi[i] &&
                            !(j >= 0 && s.soft[j] > 0);  // (a free ξ: a soft row, lo > hi ok)
      if (equality) {  // both sides active, the net multiplier is free
        const double net = s.lam_lo[i] - s.lam_hi[i];
        s.lam_lo[i] = std::max(net, 0.0), s.lam_hi[i] = std::max(-net, 0.0);
      } else {
        if (s.lam_lo[i] < -dual || s.lam_hi[i] < -dual) return reject();
        s.lam_lo[i] = std::max(s.lam_lo[i], 0.0), s.lam_hi[i] = std::max(s.lam_hi[i], 0.0);
      }
    }
    for (int j = 0; j < s.ng; ++j) {
      const int i = s.nx + s.nu + j;
      if (s.soft[j] > 0) {
        if (s.xi[j] < -feas) return reject();
        s.xi[j] = std::max(s.xi[j], 0.0);
      } else if (is_soft(k, j)) {  // ξ = 0: λ_ξ = z − λ_lo − λ_hi ≥ 0
        const double lam_xi = qp.soft_linear[k][j] - s.lam_lo[i] - s.lam_hi[i];
        if (lam_xi < -dual) return reject();
        s.lam_xi[j] = std::max(lam_xi, 0.0);
        s.soft[j] = 1;
      }
    }
    // Slacks = the sides' values, so that Residuals() reports μ = sᵀλ / m of this point.
    for (int i = 0; i < s.m; ++i) {
      const int j = i - s.nx - s.nu;
      const double xi = j >= 0 ? s.xi[j] : 0.0;
      s.s_lo[i] = s.has_lo[i] > 0 ? std::max(s.a[i] + xi - s.lo[i], 0.0) : 1.0;
      s.s_hi[i] = s.has_hi[i] > 0 ? std::max(s.hi[i] + xi - s.a[i], 0.0) : 1.0;
    }
  }
  Residuals(qp);
  return true;
}

RiccatiQpSolver::RiccatiQpSolver(const RiccatiQpOptions& options)
    : options_(options), ws_(std::make_unique<Workspace>()) {}
RiccatiQpSolver::~RiccatiQpSolver() = default;
RiccatiQpSolver::RiccatiQpSolver(RiccatiQpSolver&&) noexcept = default;
RiccatiQpSolver& RiccatiQpSolver::operator=(RiccatiQpSolver&&) noexcept = default;

void RiccatiQpSolver::Setup(const StageQp& qp, RiccatiQpSolution* solution) {
  CheckSizes(qp);
  ws_->Size(qp);
  SizeSolution(qp, solution);
}

QpStatus RiccatiQpSolver::Solve(const StageQp& qp, RiccatiQpSolution* solution) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("RiccatiQpOptions: " + why);
  CheckSizes(qp);
  Workspace& ws = *ws_;
  if (ws.nx != qp.nx || ws.nu != qp.nu || ws.ng != qp.ng) ws.Size(qp);
  const bool warm = options_.warm_start && SolutionFits(qp, *solution) &&
                    AllFinite(solution->x) && AllFinite(solution->u);
  if (!SolutionFits(qp, *solution)) SizeSolution(qp, solution);
  solution->iterations = 0;
  solution->restarted = false;
  QpStatus status = QpStatus::kNumericalFailure;
  const auto start = std::chrono::steady_clock::now();
  const bool capped = std::isfinite(options_.max_wall_time_s);
  auto out_of_time = [&] {
    return capped && std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
                             .count() > options_.max_wall_time_s;
  };
  ws.small_kernels = options_.small_kernels;
  ws.factored_this_solve = false;
  // One interior-point run from the current iterate, at most `budget` iterations (the
  // iteration-limit status when it reaches them); *done counts the iterations taken.
  // probe > 0: a small-μ attempt, ended (kIterationLimit) at the first of its first `probe`
  // iterations whose step is shorter than options_.warm_min_step (the stall of a small μ far
  // from the solution: steps of 10⁻³–10⁻² while the residuals stay put).
  // adaptive: the fraction to the boundary τ = max(0.995, 1 − μ / scale_d) instead of 0.995
  // (RiccatiQpOptions::warm_adaptive_boundary, in the small-μ attempt only).
  auto run = [&](int budget, int probe, int* done, bool adaptive) {
    QpStatus status = QpStatus::kNumericalFailure;
    const double tol = options_.tolerance;
    for (int it = 0;; ++it) {
      ws.Residuals(qp);
      const double worst = std::max({ws.res_stat, ws.res_eq, ws.res_rc, ws.mu, ws.objective});
      if (!std::isfinite(worst)) break;  // kNumericalFailure
      if (ws.res_stat <= tol * ws.scale_d && ws.res_eq <= tol * ws.scale_p &&
          ws.res_rc <= tol * ws.scale_p && ws.mu <= tol * ws.scale_d) {
        status = QpStatus::kSolved;
        break;
      }
      if (ws.Infeasible()) {
        status = QpStatus::kInfeasible;
        break;
      }
      if (it == budget || out_of_time()) {
        status = QpStatus::kIterationLimit;
        break;
      }
      // Near the solution the barrier terms of active sides reach 1e10–1e13 and the Riccati
      // recursion's P_k loses definiteness to rounding: retry with a regularisation up to 10¹⁰
      // times larger, 10² at a time (a perturbed Newton step, which the refinement below and the
      // next iterations correct) before
      // calling it a failure.
      bool factored = false;
      for (double scale = 1.0; !factored && scale <= 1e10; scale *= 1e2)
        factored = ws.Factor(qp, options_.regularization * scale);
      ws.factored_this_solve = factored;
      if (!factored) {
        const double acc = std::max(options_.acceptable_tolerance, tol);
        if (ws.res_stat <= acc * ws.scale_d && ws.res_eq <= acc * ws.scale_p &&
            ws.res_rc <= acc * ws.scale_p && ws.mu <= acc * ws.scale_d)
          status = QpStatus::kAcceptable;
        break;
      }
      // Predictor (affine) step: r_s = s λ.
      for (auto& s : ws.st) {
        s.rs_lo = s.s_lo.cwiseProduct(s.lam_lo);
        s.rs_hi = s.s_hi.cwiseProduct(s.lam_hi);
        s.rs_xi = s.xi.cwiseProduct(s.lam_xi);
      }
      ws.SolveNewton(qp);
      const double alpha_aff = std::min(1.0, ws.MaxStep());
      double comp_aff = 0;
      for (const auto& s : ws.st) {
        comp_aff += ((s.s_lo + alpha_aff * s.ds_lo).cwiseProduct(s.lam_lo + alpha_aff * s.dlam_lo) +
                     (s.s_hi + alpha_aff * s.ds_hi).cwiseProduct(s.lam_hi + alpha_aff * s.dlam_hi))
                        .sum() +
                    (s.xi + alpha_aff * s.dxi).cwiseProduct(s.lam_xi + alpha_aff * s.dlam_xi).sum();
      }
      // Centring σ = (μ_aff/μ)³ and the corrector r_s = s λ + Δs_aff Δλ_aff − σ μ (masked).
      const double mu_aff = ws.num_ineq > 0 ? comp_aff / ws.num_ineq : 0.0;
      const double sigma = ws.mu > 0 ? std::min(1.0, std::pow(mu_aff / ws.mu, 3)) : 0.0;
      const double smu = sigma * ws.mu;
      for (auto& s : ws.st) {
        s.rs_lo = (s.has_lo.array() *
                   ((s.rs_lo + s.ds_lo.cwiseProduct(s.dlam_lo)).array() - smu)).matrix();
        s.rs_hi = (s.has_hi.array() *
                   ((s.rs_hi + s.ds_hi.cwiseProduct(s.dlam_hi)).array() - smu)).matrix();
        s.rs_xi = (s.soft.array() * ((s.rs_xi + s.dxi.cwiseProduct(s.dlam_xi)).array() - smu))
                      .matrix();
      }
      ws.SolveNewton(qp);
      ws.Refine(qp, 0.1 * tol * ws.scale_d + 1e-3 * ws.res_stat);
      const double tau =
          adaptive ? std::max(kFractionToBoundary, 1.0 - ws.mu / ws.scale_d) : kFractionToBoundary;
      const double alpha = std::min(1.0, tau * ws.MaxStep());
      if (!std::isfinite(alpha)) break;
      ws.Update(alpha);
      *done = it + 1;
      if (it < probe && alpha < options_.warm_min_step) {
        status = QpStatus::kIterationLimit;
        break;
      }
    }
    return status;
  };
  if (ws.Load(qp)) {
    const bool small =
        warm && options_.warm_initial_point == RiccatiQpOptions::InitialPoint::kSmallMu;
    int done = 0;
    if (small) {
      // The small-μ start near the guess; restarted from the cold point unless it is solved
      // within its own budget (a stall or a failure of that start must not change the result).
      ws.Initialize(qp, solution, options_.warm_mu0, options_.warm_slack_min);
      const int budget = options_.warm_fallback
                             ? std::min(options_.warm_max_iterations, options_.max_iterations)
                             : options_.max_iterations;
      status = run(budget, options_.warm_fallback ? options_.warm_probe_iterations : 0, &done,
                   options_.warm_adaptive_boundary);
      solution->iterations = done;
    }
    // (Not when the wall-clock budget is spent: the attempt's last iterate is then returned.)
    if (!small || (status != QpStatus::kSolved && options_.warm_fallback && !out_of_time())) {
      solution->restarted = small;
      ws.Initialize(qp, warm ? solution : nullptr);
      ws.factored_this_solve = false;
      done = 0;
      status = run(options_.max_iterations, 0, &done, false);
      solution->iterations += done;
    }
  }
  // Copy the iterate out (also on failure: the last iterate, possibly non-finite); again after
  // an accepted polish (a rejected one leaves the IPM's copy).
  auto copy_out = [&]() {
  for (int k = 0; k <= qp.horizon; ++k) {
    const auto& s = ws.st[k];
    solution->x[k] = s.x;
    solution->u[k] = s.u;
    if (k < qp.horizon) solution->pi[k] = s.pi;
    solution->lam_x_lo[k] = s.lam_lo.head(s.nx);
    solution->lam_x_hi[k] = s.lam_hi.head(s.nx);
    solution->lam_u_lo[k] = s.lam_lo.segment(s.nx, s.nu);
    solution->lam_u_hi[k] = s.lam_hi.segment(s.nx, s.nu);
    solution->lam_g_lo[k] = s.lam_lo.tail(s.ng);
    solution->lam_g_hi[k] = s.lam_hi.tail(s.ng);
    solution->slack[k] = s.xi;
    for (int i = 0; i < s.nx + s.nu; ++i) {  // a fixed component's ν as the net of both sides
      if (s.fixed[i] == 0) continue;
      double& lo = i < s.nx ? solution->lam_x_lo[k][i] : solution->lam_u_lo[k][i - s.nx];
      double& hi = i < s.nx ? solution->lam_x_hi[k][i] : solution->lam_u_hi[k][i - s.nx];
      lo = std::max(s.nu_fix[i], 0.0), hi = std::max(-s.nu_fix[i], 0.0);
    }
  }
  solution->status = status;
  solution->objective = ws.objective;
  solution->res_stationarity = ws.res_stat;
  solution->res_equality = ws.res_eq;
  solution->res_inequality = ws.res_viol;
  solution->mu = ws.mu;
  };
  copy_out();
  solution->polished = false;
  // The IPM's last factorisation serves the polish when its guess has no active side (and
  // there is one: a start that is already optimal ends before any).
  const bool refactor = !options_.polish_reuse_factorization || !ws.factored_this_solve ||
                        ws.GuessHasActiveSide();
  if (status == QpStatus::kSolved && options_.polish &&
      ws.Polish(qp, options_.tolerance, options_.regularization, refactor)) {
    copy_out();
    solution->polished = true;
  }
  return status;
}

}  // namespace softmpc
